"""Formations and communication graphs for any number of UAVs, generated instead of listed.

``formation: {shape, count, spacing}`` gives the tracking UAVs' desired offsets p_ir and
initial states; ``topology: {generate, k}`` gives the edges and the leader links. The
generated lists replace the section before validation, so they are checked like listed ones
and a run's config.yaml holds them explicitly (a run stays reproducible from its folder).

Shapes (S = spacing, in m; rank n = 1, 2, ...):
- v: the paper's V (Table 1 is v with S = 5, count 10). UAVs 2n-1 and 2n at (-0.8 S (n+1), +-S n).
- line: a line abreast behind the leader, UAVs 2n-1 and 2n at (-S, +-S n).
- grid: rows of ceil(sqrt(M)) behind the leader, S apart, centred on its track.
- circle: a ring around the leader, its neighbours S apart (radius S / (2 sin(pi / M)), at least S).

Each UAV starts at the leader's position plus its offset, at ``initial_height`` and
``initial_velocity`` (default: the leader's height and velocity).

Graphs:
- chain: for v and line, each arm is a chain from the front (2n-1 to 2n+1, 2n to 2n+2) and the
  two front UAVs are linked (config/paper.yaml's graph); for grid and circle, UAV i to i+1.
- ring: chain, and the ends joined (the two arm tips for v and line; M to 1 otherwise).
- k_nearest: each UAV to its k nearest by offset, edges made undirected.
The leader links (b_i = 1) are the UAVs nearest the leader, unless listed.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

SHAPES = ('v', 'line', 'grid', 'circle')
GRAPHS = ('chain', 'ring', 'k_nearest')


def offsets(shape: str, count: int, spacing: float) -> list[np.ndarray]:
    """p_ir of UAVs 1..count."""
    out = []
    for i in range(1, count + 1):
        rank, side = (i + 1) // 2, (1 if i % 2 else -1)
        if shape == 'v':
            out.append(np.array([-0.8 * spacing * (rank + 1), side * spacing * rank, 0.0]))
        elif shape == 'line':
            out.append(np.array([-spacing, side * spacing * rank, 0.0]))
        elif shape == 'grid':
            cols = math.ceil(math.sqrt(count))
            row, col = divmod(i - 1, cols)
            out.append(np.array([-spacing * (row + 1), spacing * (col - (cols - 1) / 2), 0.0]))
        elif shape == 'circle':
            radius = max(spacing, spacing / (2 * math.sin(math.pi / count))) if count > 1 else spacing
            angle = 2 * math.pi * (i - 1) / count
            out.append(np.array([radius * math.cos(angle), radius * math.sin(angle), 0.0]))
        else:
            raise ValueError(f'shape must be one of {", ".join(SHAPES)}, got {shape!r}')
    return out


def initial_states(offs: Sequence[np.ndarray], leader_state: np.ndarray, height: float,
                   velocity: Sequence[float]) -> list[np.ndarray]:
    """x_i(0): at the leader's position plus the offset, at ``height``, flying ``velocity``."""
    return [np.array([leader_state[0] + p[0], leader_state[1] + p[1], height, *velocity], dtype=float)
            for p in offs]


def edges(kind: str, shape: str, offs: Sequence[np.ndarray], k: int = 2) -> list[tuple[int, int]]:
    """The undirected edges (i, j), i < j, of the generated graph on UAVs 1..len(offs)."""
    m = len(offs)
    pairs: set[tuple[int, int]] = set()
    if kind in ('chain', 'ring'):
        if shape in ('v', 'line'):
            pairs |= {(i, i + 2) for i in range(1, m - 1)}
            if m > 1:
                pairs.add((1, 2))
            tips = [max(range(1, m + 1, 2)), max(range(2, m + 1, 2), default=0)]
        else:
            pairs |= {(i, i + 1) for i in range(1, m)}
            tips = [1, m]
        if kind == 'ring' and m > 2 and tips[1] and tuple(sorted(tips)) not in pairs:
            pairs.add((min(tips), max(tips)))
    elif kind == 'k_nearest':
        if not 1 <= k < m:
            raise ValueError(f'k must be in 1..{m - 1} for {m} UAVs, got {k}')
        pts = np.array(offs)
        for i in range(m):
            d = np.linalg.norm(pts - pts[i], axis=1)
            for j in np.argsort(d, kind='stable')[1:k + 1]:
                pairs.add((min(i, int(j)) + 1, max(i, int(j)) + 1))
    else:
        raise ValueError(f'generate must be one of {", ".join(GRAPHS)}, got {kind!r}')
    return sorted(pairs)


def nearest_to_leader(offs: Sequence[np.ndarray]) -> list[int]:
    """The UAVs (ids) at the smallest distance from the leader: the default leader links."""
    d = [float(np.linalg.norm(p)) for p in offs]
    return [i + 1 for i, x in enumerate(d) if x <= min(d) + 1e-9]
