"""The linearised closed loop of the synchronous scheme (Algorithm 1), and its spectral radius.

Around the formation, with no obstacle near and no constraint of (14c)-(14f) active, the local
problem (13)-(14) is an unconstrained quadratic program: its optimum is linear in x_i(k) and in
the assumed trajectories x^_j(.|k) (eq. 8) that enter eq. (7). In the error coordinates
e = x - x_r - x_ir (the leader's prediction is exact, A x_ir = x_ir), the tracking error
z_i(l|k) = (b_i + N_i) e_i(l|k) - sum_j e^_j(l|k): the leader drops out. The state of the whole
loop is every UAV's last plan E_i(1..Np|k-1) in those coordinates (x_i(k) = E_i(1|k-1) with the
paper's vehicles, and eq. 8 shifts the rest), and one tick of the scheme is the linear map T:

    stable (errors decay) when rho(T) < 1, unstable when rho(T) > 1.

An unstable loop cannot grow past the input box (14e): it ends in a limit cycle at
+-U_max, a period-2 chatter when the dominant eigenvalue is negative real (the two arms of a
chain over-correct each other on alternate ticks).

The axes decouple (the cost is a sum of squares per axis when P_i is block-diagonal per axis), so
T is built per axis: 2 Np numbers per UAV.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import SwarmConfig
from .model import INPUT_DIM, STATE_DIM, prediction_matrices
from .scheme import leader_weight


@dataclass(frozen=True)
class Stability:
    radius: float                 # rho(T), the largest |eigenvalue| over the axes
    eigenvalue: complex           # the eigenvalue of that modulus
    axis: int                     # 0 x, 1 y, 2 z: the axis it belongs to
    size: int                     # the order of T (per axis)

    @property
    def stable(self) -> bool:
        return self.radius < 1.0

    @property
    def chatter(self) -> bool:
        """Unstable with a negative real dominant eigenvalue: a period-2 oscillation at the input limits."""
        return not self.stable and abs(self.eigenvalue.imag) < 1e-9 and self.eigenvalue.real < 0

    def describe(self) -> str:
        mode = ('period-2 chatter at the input limits' if self.chatter else
                'growing oscillation at the input limits' if not self.stable else 'errors decay')
        ev = self.eigenvalue
        shown = f'{ev.real:.4f}' if abs(ev.imag) < 1e-9 else f'{ev.real:.4f}{ev.imag:+.4f}j'
        per_tick = f', errors shrink by {self.radius:.4f} per tick' if self.stable else ''
        return (f'rho = {self.radius:.4f} ({"stable" if self.stable else "unstable"}{per_tick}; dominant '
                f'eigenvalue {shown} on axis {"xyz"[self.axis]}: {mode})')


def _axis_weight(p: np.ndarray, axis: int) -> np.ndarray:
    """P_i restricted to one axis' [p, v]; raises ValueError if P_i couples the axes."""
    idx = [axis, axis + 3]
    for other in range(3):
        if other != axis:
            o = [other, other + 3]
            if np.any(p[np.ix_(idx, o)] != 0.0):
                raise ValueError('the terminal weight P_i couples the axes: the per-axis analysis does not apply')
    return p[np.ix_(idx, idx)]


def closed_loop(cfg: SwarmConfig, axis: int = 0) -> np.ndarray:
    """T of one axis: [E_i(1..Np|k)]_i = T [E_i(1..Np|k-1)]_i, UAVs in cfg.ids order, 2 Np rows each."""
    n, dt = cfg.horizon, cfg.dt
    # eq. (14b) stacked (core.model), restricted to this axis' position and velocity, x(1..Np)
    full_phi, full_gamma = prediction_matrices(float(dt), n)
    rows = [l * STATE_DIM + c for l in range(1, n + 1) for c in (axis, axis + 3)]
    phi = full_phi[np.ix_(rows, [axis, axis + 3])]                                # e(1..Np) from e(0)
    gamma = full_gamma[np.ix_(rows, [j * INPUT_DIM + axis for j in range(n)])]     # ... from u(0..Np-1)
    a = phi[:2]                                                                   # A of eq. (6), one axis
    w = np.eye(2 * n)
    w[-2:, -2:] = _axis_weight(np.asarray(cfg.terminal_weight, dtype=float), axis)   # eq. (11)
    # eq. (8) on a plan E(1..Np|k-1): e^(l|k) = E(l+1|k-1) for l < Np, A E(Np|k-1) for l = Np
    shift = np.zeros((2 * n, 2 * n))
    for l in range(n - 1):
        shift[2 * l:2 * l + 2, 2 * (l + 1):2 * (l + 1) + 2] = np.eye(2)
    shift[-2:, -2:] = a
    first = np.zeros((2, 2 * n))
    first[:, :2] = np.eye(2)                                                          # x_i(k) = x*_i(1|k-1)
    ids = cfg.ids
    index = {u: r for r, u in enumerate(ids)}
    size = 2 * n * len(ids)
    t = np.zeros((size, size))
    for i in ids:
        nbrs = cfg.graph.neighbours(i)
        g = leader_weight(cfg, i) + len(nbrs)                                      # b_i + N_i of eq. (7)
        # min |g (phi e0 + gamma u) - s|_W^2: u = -K (g phi e0 - s), K = (g^2 G'WG)^-1 g G'W
        k = np.linalg.solve(g * g * gamma.T @ w @ gamma, g * gamma.T @ w)
        plan_from_e0 = phi - gamma @ k @ (g * phi)            # E_i(1..Np|k) per unit e_i(0|k)
        plan_from_s = gamma @ k                               # ... per unit sum_j e^_j(1..Np|k)
        r = slice(2 * n * index[i], 2 * n * (index[i] + 1))
        t[r, r] += plan_from_e0 @ first
        for j in nbrs:
            c = slice(2 * n * index[j], 2 * n * (index[j] + 1))
            t[r, c] += plan_from_s @ shift
    return t


def analyse(cfg: SwarmConfig) -> Stability:
    """rho(T) over the three axes (an axis identical to one already done is not computed again)."""
    best: Stability | None = None
    done: list[np.ndarray] = []
    for axis in range(3):
        weight = _axis_weight(np.asarray(cfg.terminal_weight, dtype=float), axis)
        if any(np.array_equal(weight, d) for d in done):
            continue
        done.append(weight)
        eig = np.linalg.eigvals(closed_loop(cfg, axis))
        top = int(np.argmax(np.abs(eig)))
        found = Stability(float(abs(eig[top])), complex(eig[top]), axis, eig.size)
        if best is None or found.radius > best.radius:
            best = found
    assert best is not None
    return best
