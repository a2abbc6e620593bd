"""The tracked UAV 0: constant-velocity flight (u = 0 in eq. 1) and its predicted horizon."""
from __future__ import annotations

import numpy as np

from .model import INPUT_DIM, step, zero_input_prediction
from .plan import REFERENCE, Plan


class Leader:
    def __init__(self, initial_state: np.ndarray, dt: float, horizon: int) -> None:
        self.state = np.asarray(initial_state, dtype=float).copy()
        self.dt = dt
        self.horizon = horizon

    def plan(self, tick: int) -> Plan:
        """x_r(0..Np|k), the reference the tracking UAVs receive at tick k."""
        return Plan(uav_id=0, tick=tick, states=zero_input_prediction(self.state, self.horizon, self.dt),
                    inputs=np.zeros((self.horizon, INPUT_DIM)), status=REFERENCE, solver_status='reference')

    def advance(self) -> None:
        self.state = step(self.state, np.zeros(INPUT_DIM), self.dt)   # eq. (1), u = 0
