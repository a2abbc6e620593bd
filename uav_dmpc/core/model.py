"""The UAV model: the discrete-time double integrator of eqs. (1)/(6) and eq. (8)."""
from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

STATE_DIM = 6   # x = [p (3), v (3)]
INPUT_DIM = 3   # u = acceleration (3)


@functools.lru_cache(maxsize=32)
def system_matrices(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """A and B of eq. (6): A = [[1, dT], [0, 1]] (x) I3, B = [dT^2/2, dT]^T (x) I3 (read-only: built once per dt)."""
    a = np.kron(np.array([[1.0, dt], [0.0, 1.0]]), np.eye(3))
    b = np.kron(np.array([[dt * dt / 2.0], [dt]]), np.eye(3))
    a.flags.writeable = b.flags.writeable = False
    return a, b


def step(x: ArrayLike, u: ArrayLike, dt: float) -> np.ndarray:
    """x(k+1) from x(k) and u(k), eq. (1)."""
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    p, v = x[:3], x[3:]
    return np.concatenate([p + dt * v + 0.5 * dt * dt * u, v + dt * u])


@functools.lru_cache(maxsize=32)
def prediction_matrices(dt: float, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """Phi, Gamma with [x(0); ...; x(N)] = Phi x(0) + Gamma [u(0); ...; u(N-1)] (eq. 14b stacked)."""
    a, b = system_matrices(dt)
    phi = np.vstack(_powers(float(dt), horizon))     # x(l) gets A^l x(0)
    gamma = np.zeros(((horizon + 1) * STATE_DIM, horizon * INPUT_DIM))
    for l in range(horizon + 1):
        for j in range(l):   # x(l) gets A^(l-1-j) B u(j)
            gamma[l * STATE_DIM:(l + 1) * STATE_DIM, j * INPUT_DIM:(j + 1) * INPUT_DIM] = \
                np.linalg.matrix_power(a, l - 1 - j) @ b
    phi.setflags(write=False)
    gamma.setflags(write=False)
    return phi, gamma


def rollout(x0: ArrayLike, inputs: ArrayLike, dt: float) -> np.ndarray:
    """The states x(0..N) under the inputs u(0..N-1), eq. (14b); shape (N+1, 6)."""
    inputs = np.asarray(inputs, dtype=float).reshape(-1, INPUT_DIM)
    phi, gamma = prediction_matrices(float(dt), inputs.shape[0])
    states = (phi @ np.asarray(x0, dtype=float) + gamma @ inputs.ravel()).reshape(-1, STATE_DIM)
    states[0] = x0   # exactly the given state, not a product with I
    return states


def zero_input_prediction(x0: ArrayLike, horizon: int, dt: float, start: int = 0) -> np.ndarray:
    """x(start..start + Np) with u = 0: rows start.. of the rollout.

    A neighbour's assumed trajectory at k = 0 (no plan yet), or (``start`` > 0) a relayed leader state
    flown on from its tick (core.scheme).
    """
    if start == 0:
        return rollout(x0, np.zeros((horizon, INPUT_DIM)), dt)
    # rows start..start + Np of Phi x0 (the inputs' term is 0): only those A^l, not the whole (start + Np)-step
    # Phi and Gamma, whose size grows with the square of a relay's age (hundreds of ticks on a 1000-UAV chain)
    phi = np.vstack(_powers(float(dt), start + horizon)[start:])
    return (phi @ np.asarray(x0, dtype=float) + np.zeros(len(phi))).reshape(-1, STATE_DIM)


_POWERS: dict[float, list[np.ndarray]] = {}   # per dt: A^0, A^1, ... (read-only), Phi's blocks


def _powers(dt: float, n: int) -> list[np.ndarray]:
    """A^0..A^n of eq. (6), each A A^(l-1): the blocks of prediction_matrices' Phi."""
    powers = _POWERS.setdefault(dt, [np.eye(STATE_DIM)])
    a, _ = system_matrices(dt)
    while len(powers) <= n:
        power = a @ powers[-1]
        power.flags.writeable = False
        powers.append(power)
    return powers[:n + 1]


def assumed_trajectory(states: ArrayLike, dt: float, shifts: int = 1) -> np.ndarray:
    """Eq. (8): x^_j(l|k) = x*_j(l+1|k-1) for l < Np, A x*_j(Np|k-1) for l = Np.

    ``shifts`` > 1 applies eq. (8) again, for a plan that is that many ticks old.
    """
    out = np.asarray(states, dtype=float)
    a, _ = system_matrices(dt)
    for _ in range(shifts):
        shifted = np.empty_like(out)
        shifted[:-1] = out[1:]
        shifted[-1] = a @ out[-1]
        out = shifted
    return out


def shifted_inputs(inputs: ArrayLike) -> np.ndarray:
    """The previous plan's inputs shifted by one tick, a zero input appended (warm start, fallback)."""
    inputs = np.asarray(inputs, dtype=float)
    out = np.empty_like(inputs)
    out[:-1] = inputs[1:]
    out[-1] = 0.0
    return out


class Dynamics:
    """The prediction model of a local MPC (mpc.model): eq. (1), or eq. (1) behind an actuator lag.

    double_integrator (lag = 0): x(k+1) = A x(k) + B (u(k) + d), eqs. (1)/(6).
    lag > 0: the acceleration a follows the command with da/dt = (u - a) / lag, integrated exactly
    over dT with u held (the plant's own lag, core.plant): with alpha = e^(-dT/lag)
        p' = p + dT v + c1 a + c2 u + dT^2/2 d,   v' = v + c3 a + c4 u + dT d,   a' = alpha a + (1 - alpha) u,
    c3 = lag (1 - alpha), c4 = dT - c3, c1 = lag (dT - c3), c2 = dT^2/2 - c1. The plans stay (p, v):
    a is the vehicle's, carried by the agent. ``d``: a constant acceleration over the horizon (the
    disturbance estimate, core.estimation; zero without one). ``step`` is plain arithmetic, so it
    builds CasADi expressions as well as it computes numbers.
    """

    def __init__(self, dt: float, lag: float = 0.0) -> None:
        self.dt, self.lag = float(dt), float(lag)
        if self.lag > 0:
            alpha = math.exp(-self.dt / self.lag)
            c3 = self.lag * (1.0 - alpha)
            c1 = self.lag * (self.dt - c3)
            self.alpha, self.c1, self.c2, self.c3, self.c4 = alpha, c1, 0.5 * self.dt ** 2 - c1, c3, self.dt - c3

    def step(self, p: Any, v: Any, a: Any, u: Any, d: Any) -> tuple[Any, Any, Any]:
        """(p, v, a) one dT on under the command u and the disturbance d (a is u without a lag)."""
        dt = self.dt
        if self.lag <= 0:
            w = u + d
            return p + dt * v + 0.5 * dt * dt * w, v + dt * w, u
        return (p + dt * v + self.c1 * a + self.c2 * u + 0.5 * dt * dt * d, v + self.c3 * a + self.c4 * u + dt * d,
                self.alpha * a + (1.0 - self.alpha) * u)

    def rollout(self, x0: ArrayLike, inputs: ArrayLike, acceleration: ArrayLike | None = None,
                disturbance: ArrayLike | None = None) -> np.ndarray:
        """x(0..N) (p, v) under the inputs u(0..N-1) from x0 and the actuators' acceleration; (N+1, 6).

        Without a lag and a disturbance it is ``rollout`` itself, bit for bit.
        """
        if self.lag <= 0 and disturbance is None:
            return rollout(x0, inputs, self.dt)
        inputs = np.asarray(inputs, dtype=float).reshape(-1, INPUT_DIM)
        x0 = np.asarray(x0, dtype=float).reshape(STATE_DIM)
        p, v = x0[:3].copy(), x0[3:].copy()
        a = np.zeros(INPUT_DIM) if acceleration is None else np.asarray(acceleration, dtype=float)
        d = np.zeros(INPUT_DIM) if disturbance is None else np.asarray(disturbance, dtype=float)
        out = [x0.copy()]
        for u in inputs:
            p, v, a = self.step(p, v, a, u, d)
            out.append(np.concatenate([p, v]))
        return np.array(out)

    def acceleration_after(self, acceleration: ArrayLike, command: ArrayLike) -> np.ndarray:
        """What the actuators deliver one dT after ``acceleration`` under ``command`` (the command itself, lag 0)."""
        u = np.asarray(command, dtype=float)
        return u.copy() if self.lag <= 0 else self.alpha * np.asarray(acceleration, dtype=float) + (1 - self.alpha) * u
