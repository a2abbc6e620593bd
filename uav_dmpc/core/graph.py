"""The communication graph of Section 2.1: adjacency a_ij, leader links b_i, N_i."""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class Graph:
    """An undirected graph on the tracking UAVs 1..M plus the leader links b_i."""

    ids: tuple[int, ...]                 # tracking UAV ids, 1..M in order
    edges: tuple[tuple[int, int], ...]   # ((i, j), ...) with i < j
    leader_links: tuple[int, ...]        # ids with b_i = 1

    @property
    def size(self) -> int:
        return len(self.ids)

    def adjacency(self) -> np.ndarray:
        """A = [a_ij], symmetric (the graph is undirected); row/col r is UAV ids[r]."""
        index = {uav: r for r, uav in enumerate(self.ids)}
        a = np.zeros((self.size, self.size))
        for i, j in self.edges:
            a[index[i], index[j]] = a[index[j], index[i]] = 1.0
        return a

    @cached_property
    def _neighbour_map(self) -> dict[int, tuple[int, ...]]:
        # built once: a lookup per UAV and tick over every edge made a 1000-UAV tick O(M^2)
        out: dict[int, list[int]] = {}
        for i, j in self.edges:
            out.setdefault(i, []).append(j)
            out.setdefault(j, []).append(i)
        return {uav: tuple(sorted(nbrs)) for uav, nbrs in out.items()}

    @cached_property
    def _leader_set(self) -> frozenset[int]:
        return frozenset(self.leader_links)

    def neighbours(self, uav: int) -> tuple[int, ...]:
        """N_i, sorted."""
        return self._neighbour_map.get(uav, ())

    def in_degree(self, uav: int) -> int:
        """N_i = sum_j a_ij."""
        return len(self.neighbours(uav))

    def b(self, uav: int) -> float:
        """b_i: 1 if UAV i receives the tracked UAV's data."""
        return 1.0 if uav in self._leader_set else 0.0

    def unreachable_from_leader(self) -> tuple[int, ...]:
        """Tracking UAVs with no path to a leader-linked UAV (their formation is undefined)."""
        seen = set(self.leader_links)
        frontier = list(seen)
        while frontier:
            node = frontier.pop()
            for nb in self.neighbours(node):
                if nb not in seen:
                    seen.add(nb)
                    frontier.append(nb)
        return tuple(u for u in self.ids if u not in seen)
