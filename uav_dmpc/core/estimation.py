"""What an agent makes of its vehicle's odometry: a Kalman filter on (p, v) and the disturbance d.

The local MPC predicts with core.model.Dynamics: eq. (1), behind an actuator lag with mpc.model
lag. A vehicle in wind is pushed by an acceleration d the model does not have, and its odometry
is noisy. Per axis the filter's state is (p, v, d): the prediction model flown under the command
the agent sent, with d a random walk (estimation.disturbance_walk per tick) and the model's own
error on v (estimation.velocity_walk per tick); the odometry measures (p, v) with
estimation.position_std / velocity_std (plant.noise by default). It is the offset-free MPC's
disturbance observer (Pannocchia & Rawlings 2003; ETH's mav_control_rw flies one): with d in the
prediction a steady wind leaves no formation offset.

The three axes share one model and one noise, so they share one covariance P; the state is a
(3, n) array, one row per axis (n = 3 with d, 2 without). Without estimation.disturbance, d is
fixed at 0 and not a state. Pure numpy, no clock: the simulator and the agent nodes fly the
same filter.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .config import Estimation
from .model import INPUT_DIM, STATE_DIM, Dynamics

NOISE_FLOOR = 1e-4   # m, m/s: the smallest measurement noise assumed (exact odometry would make P singular)
INITIAL_DISTURBANCE_STD = 0.5   # m/s^2: what d may be before the first residual


class StateEstimator:
    def __init__(self, estimation: Estimation, dynamics: Dynamics) -> None:
        self.estimation = estimation
        self.dynamics = dynamics
        self.n = 3 if estimation.disturbance else 2
        # per axis, (p, v, d) -> (p, v, d) one dT on: the model's own step (linear) on the unit states,
        # the command and the actuators' acceleration being known inputs; d is held
        columns = [dynamics.step(p, v, 0.0, 0.0, d)[:2] + (d,) for p, v, d in np.eye(3)]
        self._f = np.array(columns, dtype=float).T[:self.n, :self.n]
        self._q = np.diag([0.0, estimation.velocity_walk ** 2, estimation.disturbance_walk ** 2][:self.n])
        self._h = np.eye(self.n)[:2]
        self._r = np.diag([max(estimation.position_std, NOISE_FLOOR) ** 2,
                           max(estimation.velocity_std, NOISE_FLOOR) ** 2])
        self.x: np.ndarray | None = None     # (3 axes, n): None before the first odometry
        self.p = np.zeros((self.n, self.n))

    @property
    def started(self) -> bool:
        return self.x is not None

    @property
    def state(self) -> np.ndarray:
        """x^(k) = [p, v] (6), the filtered state."""
        assert self.x is not None, 'no odometry yet'
        return np.concatenate([self.x[:, 0], self.x[:, 1]])

    @property
    def disturbance(self) -> np.ndarray:
        """d^ (3), m/s^2: the estimated unknown acceleration (0 without estimation.disturbance)."""
        if self.x is None or self.n < 3:
            return np.zeros(INPUT_DIM)
        return self.x[:, 2].copy()

    def update(self, odometry: ArrayLike) -> None:
        """Correct with the odometry z = [p, v] (the first one starts the filter at it)."""
        z = np.asarray(odometry, dtype=float).reshape(STATE_DIM)
        zz = np.stack([z[:3], z[3:]], axis=1)           # (3 axes, 2)
        if self.x is None:
            self.x = np.zeros((INPUT_DIM, self.n))
            self.x[:, :2] = zz
            self.p = np.diag([self._r[0, 0], self._r[1, 1], INITIAL_DISTURBANCE_STD ** 2][:self.n])
            return
        s = self._h @ self.p @ self._h.T + self._r
        gain = self.p @ self._h.T @ np.linalg.inv(s)    # (n, 2)
        self.x = self.x + (zz - self.x @ self._h.T) @ gain.T
        self.p = (np.eye(self.n) - gain @ self._h) @ self.p
        self.p = 0.5 * (self.p + self.p.T)

    def predict(self, command: ArrayLike, acceleration: ArrayLike) -> None:
        """One dT on under the command flown, from the actuators' acceleration (the lag model's state)."""
        if self.x is None:
            return
        p, v, d = self.x[:, 0], self.x[:, 1], self.disturbance
        p, v, _ = self.dynamics.step(p, v, np.asarray(acceleration, dtype=float), np.asarray(command, dtype=float), d)
        x = self.x.copy()
        x[:, 0], x[:, 1] = p, v
        self.x = x
        self.p = self._f @ self.p @ self._f.T + self._q
