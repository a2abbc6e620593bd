"""A UAV's plan at one tick: what a node publishes and the simulator records."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .scheme import LeaderEstimate

OK, FALLBACK, REFERENCE = 'ok', 'fallback', 'reference'
STATUS_CODES = {OK: 0, FALLBACK: 1, REFERENCE: 2}   # = PredictedTrajectory.STATUS_*
STATUS_NAMES = {v: k for k, v in STATUS_CODES.items()}


@dataclass(frozen=True)
class Plan:
    uav_id: int
    tick: int
    states: np.ndarray = field(compare=False)   # x(0..Np|k), (Np+1, 6); states[0] = x(k)
    inputs: np.ndarray = field(compare=False)   # u(0..Np-1|k), (Np, 3)
    status: str = OK
    solver_status: str = ''
    solve_time: float = 0.0
    cost: float = 0.0
    iterations: int = 0
    fallback_count: int = 0
    late_neighbours: tuple[int, ...] = ()
    late_count: int = 0
    leader_estimate: LeaderEstimate = field(default=LeaderEstimate(), compare=False)   # relay scheme (core.scheme)
    # the largest violation of x(1..Np|k) per constraint kind (config.SLACK_KINDS: speed m/s, height m,
    # inter-UAV m, obstacle m): the slack the soft problem used; 0 on a plan inside every constraint
    slack: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    # d^ (m/s^2) the prediction flew with (estimation.disturbance, core.estimation); 0 without one
    disturbance: tuple[float, float, float] = (0.0, 0.0, 0.0)
    command_count: int = 0     # the leader's: live commands issued for ticks up to this one (/swarm/commands)

    @property
    def state(self) -> np.ndarray:
        """x(k): the UAV's state at this tick."""
        return self.states[0]

    @property
    def applied_input(self) -> np.ndarray:
        """u*(0|k): the input flown from tick k to k+1."""
        return self.inputs[0]
