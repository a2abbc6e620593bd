"""The local MPC of tracking UAV i (Section 3, eqs. 7-14) as a parametric CasADi solver.

Built once per agent; each tick's data (own state, the leader's predicted trajectory,
the neighbours' assumed trajectories, the obstacles, lambda) are solver parameters,
so a tick costs one solve and no symbolic work.

Decision variables: the inputs u(0..Np-1|k) (the states are eliminated with eq. 14b)
and, in the default 'epigraph' form, one slack s_lh >= H_ih(l|k) per obstacle and
predicted step. eq. (9) has max{., 0} with a kink at d = d_det where, with a large
lambda, the optimum sits; minimising lambda * s subject to s >= 0 and s >= g(d) is the
same problem (at the optimum s = max{g, 0}) with smooth functions only. The 'literal'
form keeps the max{} in the cost; it exists to test that equivalence.
"""
import contextlib
import os
import sys
import time
from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from .model import INPUT_DIM, STATE_DIM, prediction_matrices, system_matrices

FORMS = ('epigraph', 'literal')
# A returned plan must satisfy (14c)-(14f) to this tolerance, or it is not flown.
FEASIBILITY_TOLERANCE = 1e-6


@dataclass(frozen=True)
class LocalProblem:
    """What UAV i's problem (13)-(14) fixes for a whole run."""

    uav_id: int
    dt: float
    horizon: int
    limits: object           # config.Limits
    safety: object           # config.Safety
    terminal_weight: np.ndarray
    leader_link: float       # b_i
    offset: np.ndarray       # p_ir
    neighbour_ids: tuple     # N_i
    neighbour_offsets: np.ndarray   # p_jr, one row per neighbour
    n_obstacles: int
    solver: object           # config.SolverOptions


def local_problem(cfg, uav_id):
    """UAV ``uav_id``'s LocalProblem from a SwarmConfig."""
    nbrs = cfg.graph.neighbours(uav_id)
    return LocalProblem(
        uav_id=uav_id, dt=cfg.dt, horizon=cfg.horizon, limits=cfg.limits, safety=cfg.safety,
        terminal_weight=cfg.terminal_weight, leader_link=cfg.graph.b(uav_id),
        offset=cfg.uav(uav_id).offset,
        neighbour_ids=nbrs,
        neighbour_offsets=np.array([cfg.uav(j).offset for j in nbrs]).reshape(-1, 3),
        n_obstacles=len(cfg.obstacles), solver=cfg.solver)


@dataclass(frozen=True)
class Solution:
    ok: bool                 # converged and feasible to FEASIBILITY_TOLERANCE
    inputs: np.ndarray       # (Np, 3)
    cost: float              # J_i(k), eq. (10), at these inputs
    status: str              # the solver's return status (or why the plan was refused)
    iterations: int
    solve_time: float        # s, wall time of the solver call


def obstacle_margin(d, safety, exp=ca.exp):
    """The argument of max{., 0} in eq. (9): exp(-(d - d_o,saf)/(d_det - d_o,saf) + 1) - 1.

    Symbolic with the default ``exp``; pass np.exp for numbers.
    """
    d_saf, d_det = safety.obstacle_distance, safety.detection_range
    return exp(-(d - d_saf) / (d_det - d_saf) + 1.0) - 1.0


@contextlib.contextmanager
def _quiet_stdout():
    """Silence C-level stdout (qpOASES prints its licence banner when a solver is built)."""
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError):
        yield
        return
    try:
        with open(os.devnull, 'wb') as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def solver_plugin(options):
    """The CasADi nlpsol plugin and its options for a config.SolverOptions."""
    if options.backend == 'ipopt':
        return 'ipopt', {'error_on_fail': False, 'print_time': False, 'ipopt': {
            'print_level': 0, 'sb': 'yes', 'tol': options.tolerance,
            'constr_viol_tol': options.tolerance, 'max_iter': options.max_iterations}}
    qp_opts = {'error_on_fail': False}
    if options.qpsol == 'qrqp':
        qp_opts.update({'print_iter': False, 'print_header': False, 'print_info': False})
    elif options.qpsol == 'qpoases':
        qp_opts.update({'printLevel': 'none', 'sparse': False})
    return 'sqpmethod', {
        'error_on_fail': False, 'print_time': False, 'print_header': False, 'print_iteration': False,
        'print_status': False, 'qpsol': options.qpsol, 'qpsol_options': qp_opts,
        'hessian_approximation': 'exact', 'convexify_strategy': 'eigen-clip',
        'max_iter': options.max_iterations, 'tol_pr': options.tolerance, 'tol_du': options.tolerance}


class LocalMPC:
    """min J_i(k) (13) subject to (14a)-(14f) for one tracking UAV."""

    def __init__(self, problem, form='epigraph'):
        if form not in FORMS:
            raise ValueError(f'form must be one of {FORMS}, got {form!r}')
        self.problem = problem
        self.form = form
        n, n_nb, n_obs = problem.horizon, len(problem.neighbour_ids), problem.n_obstacles
        self._n, self._n_nb, self._n_obs = n, n_nb, n_obs
        phi, gamma = prediction_matrices(float(problem.dt), n)
        rows = [l * STATE_DIM + c for l in range(1, n + 1) for c in (0, 1)]
        self._xy_prediction = (phi[rows], gamma[rows])
        self._offsets_sum = np.concatenate([problem.neighbour_offsets.sum(axis=0), np.zeros(3)])   # sum_j x_jr
        a, b = system_matrices(problem.dt)

        # Parameters: x_i(k); the reference r(0..Np|k) of eq. (7) (see parameters()); the neighbours'
        # assumed positions p^_j(1..Np|k) for (14f); the obstacle positions; lambda.
        x0 = ca.SX.sym('x0', STATE_DIM)
        ref = ca.SX.sym('r', STATE_DIM, n + 1)
        pj = [ca.SX.sym(f'p{j}', 3, n) for j in problem.neighbour_ids]
        obs = ca.SX.sym('obs', 2, n_obs)
        lam = ca.SX.sym('lam')
        p = ca.vertcat(x0, ca.vec(ref), *[ca.vec(m) for m in pj], ca.vec(obs), lam)
        gain = problem.leader_link + n_nb    # b_i + N_i
        u = ca.SX.sym('u', INPUT_DIM, n)

        x = [x0]                                            # eq. (14a)
        for l in range(n):
            x.append(ca.mtimes(a, x[l]) + ca.mtimes(b, u[:, l]))   # eq. (14b)

        def z(l):
            # eq. (7): b_i (x - x_r - x_ir) + sum_j (x - x_ir - x^_j + x_jr) = (b_i + N_i) x - r
            return gain * x[l] - ref[:, l]

        j_for = 0                                           # eq. (11)
        for l in range(n):
            zl = z(l)
            j_for = j_for + ca.dot(zl, zl)
        zn = z(n)
        j_for = j_for + ca.mtimes([zn.T, ca.DM(problem.terminal_weight), zn])

        def dist(l, h):                                     # d_ih(l|k), horizontal
            dp = x[l][0:2] - obs[:, h]
            return ca.sqrt(ca.dot(dp, dp))

        margins = [[obstacle_margin(dist(l, h), problem.safety) for h in range(n_obs)] for l in range(n + 1)]
        h_literal = [[ca.fmax(mg, 0) for mg in row] for row in margins]   # eq. (9)
        j_obs_literal = sum((sum(row, ca.SX(0)) for row in h_literal), ca.SX(0))   # eq. (12)
        cost_literal = j_for + lam * j_obs_literal          # eq. (10)

        lim, saf = problem.limits, problem.safety
        g, lbg, ubg = [], [], []
        for l in range(1, n + 1):                           # x(0|k) is given: constrain l = 1..Np
            v, pos = x[l][3:6], x[l][0:3]
            g.append(ca.dot(v, v))                          # eq. (14c), squared (smooth)
            lbg.append(lim.speed_min ** 2)
            ubg.append(lim.speed_max ** 2)
            g.append(pos[2])                                # eq. (14d)
            lbg.append(lim.height_min)
            ubg.append(lim.height_max)
            for m in pj:                                    # eq. (14f), squared
                dp = pos - m[:, l - 1]
                g.append(ca.dot(dp, dp))
                lbg.append(saf.inter_uav_distance ** 2)
                ubg.append(ca.inf)
        n_phys = len(g)
        self._cost = ca.Function('J', [u, p], [cost_literal])
        self._lbg_phys = np.array(lbg, dtype=float)
        self._ubg_phys = np.array(ubg, dtype=float)

        if form == 'epigraph':
            s = ca.SX.sym('s', max(n_obs * n, 0))
            j_obs = sum(h_literal[0], ca.SX(0))             # l = 0: no decision variable in it
            for l in range(1, n + 1):
                for h in range(n_obs):
                    sl = s[(l - 1) * n_obs + h]
                    j_obs = j_obs + sl
                    g.append(sl - margins[l][h])           # s_lh >= g(d_lh), and s_lh >= 0 below
                    lbg.append(0.0)
                    ubg.append(ca.inf)
            cost = j_for + lam * j_obs
            w = ca.vertcat(ca.vec(u), s)
            n_s = s.numel()
        else:
            cost = cost_literal
            w = ca.vec(u)
            n_s = 0
        self._n_s = n_s
        self._lbx = np.concatenate([np.full(INPUT_DIM * n, lim.input_min), np.zeros(n_s)])   # eq. (14e)
        self._ubx = np.concatenate([np.full(INPUT_DIM * n, lim.input_max), np.full(n_s, np.inf)])
        self._lbg = np.array(lbg, dtype=float)
        self._ubg = np.array(ubg, dtype=float)
        # constant arguments as DM once: each numpy -> DM conversion costs a Python call per solve
        self._bounds = {k: ca.DM(v) for k, v in
                        (('lbx', self._lbx), ('ubx', self._ubx), ('lbg', self._lbg), ('ubg', self._ubg))}
        self._n_phys = n_phys
        self._nlp = {'x': w, 'p': p, 'f': cost, 'g': ca.vertcat(*g)}
        with _quiet_stdout():
            plugin, options = solver_plugin(problem.solver)
            self._solver = ca.nlpsol(f'uav{problem.uav_id}', plugin, self._nlp, options)
            # A second solver tried when the first fails, before the caller falls back.
            self._rescue = None
            if problem.solver.rescue and problem.solver.rescue != problem.solver.backend:
                plugin, options = solver_plugin(replace(problem.solver, backend=problem.solver.rescue))
                self._rescue = ca.nlpsol(f'uav{problem.uav_id}_rescue', plugin, self._nlp, options)

    def parameters(self, x0, leader, neighbours, obstacles, weight):
        """The parameter vector of one solve (column-major, as ca.vec).

        r(l) = b_i (x_r(l) + x_ir) + sum_j (x_ir + x^_j(l) - x_jr), so that z_i(l) = (b_i + N_i) x_i(l) - r(l)
        is eq. (7); only their positions p^_j(1..Np) enter (14f). Fewer numbers cross into CasADi.
        """
        n, prob = self._n, self.problem
        leader = np.asarray(leader, dtype=float).reshape(n + 1, STATE_DIM)
        nb = np.asarray(neighbours, dtype=float).reshape(self._n_nb, n + 1, STATE_DIM)
        x_ir = np.concatenate([prob.offset, np.zeros(3)])
        ref = prob.leader_link * (leader + x_ir) + self._n_nb * x_ir + nb.sum(axis=0) - self._offsets_sum
        obstacles = np.asarray(obstacles, dtype=float).reshape(self._n_obs, 2)
        return np.concatenate([np.asarray(x0, dtype=float).ravel(), ref.ravel(), nb[:, 1:, :3].ravel(),
                               obstacles.ravel(), [float(weight)]])

    def cost(self, x0, inputs, leader, neighbours, obstacles, weight):
        """J_i(k) of eq. (10) (literal form) at the given inputs."""
        p = self.parameters(x0, leader, neighbours, obstacles, weight)
        return float(self._cost(np.asarray(inputs, dtype=float).T, p))

    def solve(self, x0, leader, neighbours, obstacles, weight, guess):
        """Solve (13)-(14) warm-started at the inputs ``guess`` (Np, 3)."""
        n = self._n
        p = self.parameters(x0, leader, neighbours, obstacles, weight)
        guess = np.clip(np.asarray(guess, dtype=float).reshape(n, INPUT_DIM),
                        self.problem.limits.input_min, self.problem.limits.input_max)
        start = time.perf_counter()
        w0 = guess.ravel()      # row (l) major == ca.vec of the 3 x Np matrix
        if self._n_s:
            w0 = np.concatenate([w0, self._slack_start(x0, guess, p)])
        ok, inputs, status, iterations, cost = self._run(self._solver, w0, p)
        if not ok and self._rescue is not None:
            first = status
            ok, inputs, status, more, cost = self._run(self._rescue, w0, p)
            iterations += more
            status = f'{first}; rescue {self.problem.solver.rescue}: {status}'
        elapsed = time.perf_counter() - start
        if not ok:   # the optimal value of a failed solve means nothing: evaluate eq. (10) itself
            cost = float(self._cost(inputs.T, p)) if np.all(np.isfinite(inputs)) else float('nan')
        return Solution(ok=ok, inputs=inputs, cost=cost, status=status, iterations=iterations,
                        solve_time=elapsed)

    def _slack_start(self, x0, guess, p):
        """max{g(d), 0} along the guess (numpy): the slacks of the epigraph form start on their bound."""
        phi, gamma = self._xy_prediction
        xy = (phi @ x0 + gamma @ guess.ravel()).reshape(-1, 1, 2)         # p_xy(1..Np) under the guess
        obs = p[-1 - 2 * self._n_obs:-1].reshape(1, self._n_obs, 2)
        d = np.sqrt(((xy - obs) ** 2).sum(axis=2))
        return np.maximum(obstacle_margin(d, self.problem.safety, np.exp), 0.0).ravel()

    def _run(self, solver, w0, p):
        n = self._n
        out = solver(x0=w0, p=p, **self._bounds)
        try:
            stats = solver.stats()
        except RuntimeError as exc:   # sqpmethod can fail to report on some failed solves
            stats = {'success': False, 'return_status': f'no solver status ({str(exc).splitlines()[-1]})'}
        w = np.asarray(out['x']).ravel()
        inputs = w[:INPUT_DIM * n].reshape(n, INPUT_DIM)
        status = str(stats.get('return_status', 'unknown'))
        ok = bool(stats.get('success', False)) and bool(np.all(np.isfinite(w)))
        if ok:
            g = np.asarray(out['g']).ravel()[:self._n_phys]    # (14c), (14d), (14f) at the solution
            lim = self.problem.limits
            worst = max(np.max(self._lbg_phys - g, initial=0.0), np.max(g - self._ubg_phys, initial=0.0),
                        np.max(lim.input_min - inputs, initial=0.0), np.max(inputs - lim.input_max, initial=0.0))
            if worst > FEASIBILITY_TOLERANCE:
                ok, status = False, f'{status} (violates (14) by {worst:.3g})'
            else:   # round-off beyond the box of (14e) (~1e-14) is clipped so the flown input is exact
                inputs = np.clip(inputs, self.problem.limits.input_min, self.problem.limits.input_max)
        # at the optimum s = max{g, 0}, so the solver's objective is J_i(k) of eq. (10)
        return ok, inputs, status, int(stats.get('iter_count', 0)), float(out['f'])
