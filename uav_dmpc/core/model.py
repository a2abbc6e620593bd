"""The UAV model: the discrete-time double integrator of eqs. (1)/(6) and eq. (8)."""
from __future__ import annotations

import functools

import numpy as np
from numpy.typing import ArrayLike

STATE_DIM = 6   # x = [p (3), v (3)]
INPUT_DIM = 3   # u = acceleration (3)


def system_matrices(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """A and B of eq. (6): A = [[1, dT], [0, 1]] (x) I3, B = [dT^2/2, dT]^T (x) I3."""
    a = np.kron(np.array([[1.0, dt], [0.0, 1.0]]), np.eye(3))
    b = np.kron(np.array([[dt * dt / 2.0], [dt]]), np.eye(3))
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
    phi = np.zeros(((horizon + 1) * STATE_DIM, STATE_DIM))
    gamma = np.zeros(((horizon + 1) * STATE_DIM, horizon * INPUT_DIM))
    power = np.eye(STATE_DIM)
    for l in range(horizon + 1):
        phi[l * STATE_DIM:(l + 1) * STATE_DIM] = power
        for j in range(l):   # x(l) gets A^(l-1-j) B u(j)
            gamma[l * STATE_DIM:(l + 1) * STATE_DIM, j * INPUT_DIM:(j + 1) * INPUT_DIM] = \
                np.linalg.matrix_power(a, l - 1 - j) @ b
        power = a @ power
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


def zero_input_prediction(x0: ArrayLike, horizon: int, dt: float) -> np.ndarray:
    """x(0..Np) with u = 0: a neighbour's assumed trajectory at k = 0 (no plan yet)."""
    return rollout(x0, np.zeros((horizon, INPUT_DIM)), dt)


def assumed_trajectory(states: ArrayLike, dt: float, shifts: int = 1) -> np.ndarray:
    """Eq. (8): x^_j(l|k) = x*_j(l+1|k-1) for l < Np, A x*_j(Np|k-1) for l = Np.

    ``shifts`` > 1 applies eq. (8) again, for a plan that is that many ticks old.
    """
    out = np.asarray(states, dtype=float)
    a, _ = system_matrices(dt)
    for _ in range(shifts):
        out = np.vstack([out[1:], a @ out[-1]])
    return out


def shifted_inputs(inputs: ArrayLike) -> np.ndarray:
    """The previous plan's inputs shifted by one tick, a zero input appended (warm start, fallback)."""
    inputs = np.asarray(inputs, dtype=float)
    return np.vstack([inputs[1:], np.zeros((1, INPUT_DIM))])
