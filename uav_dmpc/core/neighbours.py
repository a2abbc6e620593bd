"""What UAV i assumes of its neighbours at tick k (eq. 8), from the plans it has received.

Plans are kept by tick: a fast neighbour may publish its tick-k plan before UAV i has
solved tick k, and tick k must still be solved from that neighbour's tick k-1 plan.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .model import assumed_trajectory, zero_input_prediction
from .scheme import LeaderEstimate

INITIAL = -1   # the 'plan' of tick -1: the zero-input prediction from x_j(0), used as is at k = 0
_UNKNOWN = LeaderEstimate()   # frozen: one for every neighbour that has carried none (every scheme but relay)


class NeighbourBook:
    def __init__(self, initial_states: Mapping[int, np.ndarray], dt: float, horizon: int) -> None:
        self.dt = dt
        self._plans: dict[int, dict[int, np.ndarray]] = {j: {} for j in initial_states}
        self._estimates: dict[int, dict[int, LeaderEstimate]] = {j: {} for j in initial_states}
        self._initial = {j: zero_input_prediction(x0, horizon, dt) for j, x0 in initial_states.items()}

    @property
    def ids(self) -> tuple[int, ...]:
        return tuple(sorted(self._plans))

    def receive(self, uav_id: int, tick: int, states: np.ndarray, estimate: LeaderEstimate | None = None) -> None:
        self._plans[uav_id][tick] = states
        if estimate is not None and estimate.known:
            self._estimates.setdefault(uav_id, {})[tick] = estimate

    def leader_estimate(self, uav_id: int, tick: int) -> LeaderEstimate:
        """The leader estimate carried by the plan that ``assumed(uav_id, tick)`` starts from (relay scheme).

        From a plan older than ``tick`` only, like the assumed trajectory: a neighbour that is a tick
        ahead must not make tick k's solve depend on when its plan arrived.
        """
        held = self._estimates.get(uav_id)
        if not held:
            return _UNKNOWN
        older = [t for t in held if t < tick]
        return held[max(older)] if older else _UNKNOWN

    def has(self, uav_id: int, tick: int) -> bool:
        return tick in self._plans[uav_id] or tick == INITIAL

    def follow(self, uav_id: int, tick: int, states: np.ndarray, estimate: LeaderEstimate | None = None) -> None:
        """Follow ``uav_id`` again (a neighbour that rejoined), from its plan of ``tick``.

        That plan serves tick ``tick + 1`` on (see ``serves``): a neighbour that rejoins ahead
        of UAV i cannot be assumed at the ticks before it (its x_j(0|k) is not in the plan).
        """
        self._plans[uav_id] = {tick: states}
        self._estimates[uav_id] = {tick: estimate} if estimate is not None and estimate.known else {}

    def serves(self, uav_id: int, tick: int) -> bool:
        """Whether ``assumed(uav_id, tick)`` has a plan or x_j(0) to start from."""
        return uav_id in self._initial or any(t < tick for t in self._plans.get(uav_id, ()))

    def forget(self, uav_id: int) -> None:
        """Stop following ``uav_id`` (a lost neighbour)."""
        self._plans.pop(uav_id, None)
        self._estimates.pop(uav_id, None)
        self._initial.pop(uav_id, None)

    def forget_before(self, tick: int) -> None:
        """Drop plans older than ``tick`` (keeps the newest one of each neighbour)."""
        held: list[dict[int, Any]] = [*self._plans.values(), *self._estimates.values()]
        for plans in held:
            if len(plans) < 2:      # the newest is always kept: nothing to drop (most neighbours, most ticks)
                continue
            older = [t for t in plans if t < tick]
            if len(older) > 1:
                older.remove(max(older))
                for t in older:
                    del plans[t]

    def assumed(self, uav_id: int, tick: int) -> tuple[np.ndarray, bool]:
        """x^_j(0..Np|k) and whether it was extrapolated because the tick k-1 plan is missing."""
        plans = self._plans[uav_id]
        last = plans.get(tick - 1)
        if last is not None:    # the tick k-1 plan (most ticks): it is the newest older than k
            return assumed_trajectory(last, self.dt), False
        older = [t for t in plans if t < tick]
        if not older:
            if uav_id not in self._initial:
                raise ValueError(f'no plan of UAV {uav_id} older than tick {tick} to assume it from')
            out = self._initial[uav_id]
            for _ in range(tick):      # eq. (8) again for each tick without any plan
                out = assumed_trajectory(out, self.dt)
            return out, tick > 0
        have = max(older)
        return assumed_trajectory(self._plans[uav_id][have], self.dt, shifts=tick - have), have < tick - 1
