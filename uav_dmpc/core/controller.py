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

from .model import INPUT_DIM, STATE_DIM, rollout, system_matrices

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


def obstacle_margin(d, safety):
    """The argument of max{., 0} in eq. (9): exp(-(d - d_o,saf)/(d_det - d_o,saf) + 1) - 1."""
    d_saf, d_det = safety.obstacle_distance, safety.detection_range
    return ca.exp(-(d - d_saf) / (d_det - d_saf) + 1.0) - 1.0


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
        a, b = system_matrices(problem.dt)

        # Parameters: x_i(k), x_r(0..Np|k), x^_j(0..Np|k) for j in N_i, obstacle positions, lambda.
        x0 = ca.SX.sym('x0', STATE_DIM)
        xr = ca.SX.sym('xr', STATE_DIM, n + 1)
        xj = [ca.SX.sym(f'xj{j}', STATE_DIM, n + 1) for j in problem.neighbour_ids]
        obs = ca.SX.sym('obs', 2, n_obs)
        lam = ca.SX.sym('lam')
        p = ca.vertcat(x0, ca.vec(xr), *[ca.vec(m) for m in xj], ca.vec(obs), lam)
        u = ca.SX.sym('u', INPUT_DIM, n)

        x = [x0]                                            # eq. (14a)
        for l in range(n):
            x.append(ca.mtimes(a, x[l]) + ca.mtimes(b, u[:, l]))   # eq. (14b)

        x_ir = ca.vertcat(ca.DM(problem.offset), ca.DM.zeros(3))
        x_jr = [ca.vertcat(ca.DM(o), ca.DM.zeros(3)) for o in problem.neighbour_offsets]

        def z(l):                                           # eq. (7)
            err = problem.leader_link * (x[l] - xr[:, l] - x_ir)
            for m, off in zip(xj, x_jr):
                err = err + (x[l] - x_ir - m[:, l] + off)
            return err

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
            for m in xj:                                    # eq. (14f), squared
                dp = pos - m[0:3, l]
                g.append(ca.dot(dp, dp))
                lbg.append(saf.inter_uav_distance ** 2)
                ubg.append(ca.inf)
        n_phys = len(g)
        self._constraints = ca.Function('g', [u, p], [ca.vertcat(*g)])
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
            self._slack_guess = ca.Function('s0', [u, p], [ca.vertcat(*[
                ca.fmax(margins[l][h], 0) for l in range(1, n + 1) for h in range(n_obs)])] if n_obs else [ca.DM.zeros(0)])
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
        """The parameter vector of one solve (column-major, as ca.vec)."""
        n = self._n
        leader = np.asarray(leader, dtype=float).reshape(n + 1, STATE_DIM)
        nb = np.asarray(neighbours, dtype=float).reshape(self._n_nb, n + 1, STATE_DIM)
        obstacles = np.asarray(obstacles, dtype=float).reshape(self._n_obs, 2)
        return np.concatenate([np.asarray(x0, dtype=float).ravel(), leader.ravel(),
                               nb.ravel(), obstacles.ravel(), [float(weight)]])

    def cost(self, x0, inputs, leader, neighbours, obstacles, weight):
        """J_i(k) of eq. (10) (literal form) at the given inputs."""
        p = self.parameters(x0, leader, neighbours, obstacles, weight)
        return float(self._cost(np.asarray(inputs, dtype=float).T, p))

    def violation(self, inputs, p):
        """The largest violation of (14c)-(14f) and (14e) by ``inputs``; 0 if feasible."""
        inputs = np.asarray(inputs, dtype=float)
        g = np.asarray(self._constraints(inputs.T, p)).ravel()
        lim = self.problem.limits
        worst = max(np.max(self._lbg_phys - g, initial=0.0), np.max(g - self._ubg_phys, initial=0.0))
        return max(worst, np.max(lim.input_min - inputs, initial=0.0), np.max(inputs - lim.input_max, initial=0.0))

    def solve(self, x0, leader, neighbours, obstacles, weight, guess):
        """Solve (13)-(14) warm-started at the inputs ``guess`` (Np, 3)."""
        n = self._n
        p = self.parameters(x0, leader, neighbours, obstacles, weight)
        guess = np.clip(np.asarray(guess, dtype=float).reshape(n, INPUT_DIM),
                        self.problem.limits.input_min, self.problem.limits.input_max)
        w0 = guess.ravel()      # row (l) major == ca.vec of the 3 x Np matrix
        if self._n_s:
            w0 = np.concatenate([w0, np.asarray(self._slack_guess(guess.T, p)).ravel()])
        start = time.perf_counter()
        ok, inputs, status, iterations = self._run(self._solver, w0, p)
        if not ok and self._rescue is not None:
            first = status
            ok, inputs, status, more = self._run(self._rescue, w0, p)
            iterations += more
            status = f'{first}; rescue {self.problem.solver.rescue}: {status}'
        elapsed = time.perf_counter() - start
        cost = float(self._cost(inputs.T, p)) if np.all(np.isfinite(inputs)) else float('nan')
        return Solution(ok=ok, inputs=inputs, cost=cost, status=status, iterations=iterations,
                        solve_time=elapsed)

    def _run(self, solver, w0, p):
        n = self._n
        out = solver(x0=w0, p=p, lbx=self._lbx, ubx=self._ubx, lbg=self._lbg, ubg=self._ubg)
        stats = solver.stats()
        w = np.asarray(out['x']).ravel()
        inputs = w[:INPUT_DIM * n].reshape(n, INPUT_DIM)
        status = str(stats.get('return_status', 'unknown'))
        ok = bool(stats.get('success', False)) and bool(np.all(np.isfinite(w)))
        if ok:
            worst = self.violation(inputs, p)
            if worst > FEASIBILITY_TOLERANCE:
                ok, status = False, f'{status} (violates (14) by {worst:.3g})'
            else:   # round-off beyond the box of (14e) (~1e-14) is clipped so the flown input is exact
                inputs = np.clip(inputs, self.problem.limits.input_min, self.problem.limits.input_max)
        return ok, inputs, status, int(stats.get('iter_count', 0))

    def predicted_states(self, x0, inputs):
        """x(0..Np|k) under ``inputs`` (eq. 14b), computed in numpy."""
        return rollout(x0, inputs, self.problem.dt)
