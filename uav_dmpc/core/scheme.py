"""The DMPC schemes: the paper's, and one stabilised for long chains (``mpc.scheme``).

paper: Algorithm 1 as published. Only the UAVs with b_i = 1 see the leader; the rest track
    their neighbours' assumed trajectories (eq. 8). On a chain, a UAV with b_i = 0 weighs only
    its two neighbours, and the synchronous update over-corrects: the linearised loop
    (core.stability) has a negative eigenvalue that leaves the unit circle as the chain grows
    (the V of Table 1 with 16 UAVs converges, with 25 it chatters at +-U_max).
relay: every UAV also tracks the leader through a relayed estimate of its state: the leader-linked
    UAVs hear x_r(k) from the leader, and every plan carries the freshest leader state its UAV
    holds (with its tick), so the estimate moves one hop per tick along the graph and a UAV h hops
    away holds x_r(k - h + 1), extrapolated to tick k with the leader's model (eq. 1, u = 0) as
    eq. (8) extrapolates a late plan. In eq. (7) a UAV with b_i = 0 then weighs that estimate with
    b~ = ``mpc.relay_weight`` instead of 0. This is the distributed observer of leader-following
    consensus (Hong, Hu and Gao, "Tracking control for multi-agent consensus with an active leader
    and variable topology", Automatica 42(7), 2006; Su and Huang, "Cooperative output regulation
    of linear multi-agent systems", IEEE TAC 57(4), 2012) inside the paper's local problem: every
    UAV is pinned to the leader, so the diagonal of eq. (7) dominates its neighbour terms
    (b~ + N_i > N_i) and the synchronous update no longer over-corrects, whatever the chain's length.
    No other message and no other solve: the estimate rides on the plans already exchanged.
    Until its first estimate arrives a UAV's relayed term holds it to its own zero-input
    prediction (damping only), so nothing is assumed that the graph did not carry.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .model import zero_input_prediction

if TYPE_CHECKING:
    from .config import SwarmConfig

SCHEMES = ('paper', 'relay')
NO_ESTIMATE = -1   # the tick of a leader estimate not yet received


def scheme_problem(scheme: object) -> str | None:
    """Why ``scheme`` is not a scheme of ``SCHEMES``, or None."""
    return None if scheme in SCHEMES else f'must be one of {", ".join(SCHEMES)}, got {scheme!r}'


def leader_weight(cfg: SwarmConfig, uav: int) -> float:
    """The weight of the leader term in UAV ``uav``'s eq. (7): b_i, or b~ for b_i = 0 under relay."""
    b = cfg.graph.b(uav)
    if cfg.scheme == 'relay' and b == 0.0:
        return cfg.relay_weight
    return b


@dataclass(frozen=True)
class LeaderEstimate:
    """The leader's state x_r at ``tick`` as a UAV holds it (tick NO_ESTIMATE: none yet)."""

    tick: int = NO_ESTIMATE
    state: np.ndarray | None = None

    @property
    def known(self) -> bool:
        return self.tick != NO_ESTIMATE and self.state is not None

    def fresher(self, other: LeaderEstimate) -> LeaderEstimate:
        """The newer of the two (this one on a tie)."""
        return other if other.known and (not self.known or other.tick > self.tick) else self

    def prediction(self, tick: int, horizon: int, dt: float) -> np.ndarray:
        """x^_r(0..Np|tick): the estimate flown on with u = 0 (eq. 1) from its tick to tick + l."""
        assert self.state is not None, 'prediction() of an unknown estimate'
        age = max(tick - self.tick, 0)
        return zero_input_prediction(self.state, horizon, dt, start=age)
