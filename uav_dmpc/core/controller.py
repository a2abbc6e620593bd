"""The local MPC of tracking UAV i (Section 3, eqs. 7-14) as a parametric CasADi solver.

Built once per agent; each tick's data (own state, the leader's predicted trajectory,
the neighbours' assumed trajectories, the obstacles, lambda) are solver parameters,
so a tick costs one solve and no symbolic work.

Decision variables: the inputs u(0..Np-1|k) (the states are eliminated with eq. 14b);
in the default 'epigraph' form, one slack s_lh >= H_ih(l|k) per obstacle and predicted
step; and with mpc.constraints: soft (config.Constraints), one slack per predicted step and
constraint kind (speed, height, inter-UAV, obstacle distance), so the problem has a solution
from any state the vehicle is in. eq. (9) has max{., 0} with a kink at d = d_det where, with a large
lambda, the optimum sits; minimising lambda * s subject to s >= 0 and s >= g(d) is the
same problem (at the optimum s = max{g, 0}) with smooth functions only. The 'literal'
form keeps the max{} in the cost; it exists to test that equivalence.
"""
from __future__ import annotations

import contextlib
import functools
import math
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from typing import Any, ParamSpec, TypeVar

import casadi as ca
import numpy as np

from .config import SLACK_KINDS, Constraints, Limits, Safety, SolverOptions, SwarmConfig
from .model import INPUT_DIM, STATE_DIM, Dynamics, system_matrices
from .scheme import leader_weight

FORMS = ('epigraph', 'literal')
# A returned plan must satisfy (14c)-(14f) to this tolerance, or it is not flown.
FEASIBILITY_TOLERANCE = 1e-6
_P = ParamSpec('_P')
_R = TypeVar('_R')
_INTERRUPTED = 'KeyboardInterrupt'   # how CasADi reports a signal handler's exception raised during a call


def _interruption(exc: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl-C or stop signal behind an error raised from inside CasADi, if that is what it is.

    CasADi runs Python's signal handlers inside a solve (and calls Python from C to convert its
    results), so a handler's KeyboardInterrupt comes back as a RuntimeError naming it, or as a
    SystemError caused by it: an interruption, not a solver failure.
    """
    seen: BaseException | None = exc
    while seen is not None:
        if isinstance(seen, KeyboardInterrupt):
            return seen
        seen = seen.__cause__ or seen.__context__
    return KeyboardInterrupt('interrupted during a solve') if _INTERRUPTED in str(exc) else None


def _interruptible(call: Callable[_P, _R]) -> Callable[_P, _R]:
    """``call``, with a Ctrl-C or stop signal that lands inside any CasADi call it makes raised as itself.

    Not only the solver: evaluating eq. (10) or the slacks is a CasADi call too, and a signal can land
    there as well (it did, in the slack start).
    """
    @functools.wraps(call)
    def wrapper(*args: _P.args, **kwargs: _P.kwargs) -> _R:
        try:
            return call(*args, **kwargs)
        except (RuntimeError, SystemError) as exc:
            stop = _interruption(exc)
            if stop is None:
                raise
            raise stop from None
    return wrapper


@dataclass(frozen=True)
class LocalProblem:
    """What UAV i's problem (13)-(14) fixes for a whole run."""

    uav_id: int
    dt: float
    horizon: int
    limits: Limits
    safety: Safety
    terminal_weight: np.ndarray
    leader_link: float       # b_i (or the relay scheme's b~, core.scheme)
    offset: np.ndarray       # p_ir
    neighbour_ids: tuple[int, ...]   # N_i
    neighbour_offsets: np.ndarray   # p_jr, one row per neighbour
    n_obstacles: int
    solver: SolverOptions
    constraints: Constraints = Constraints()
    lag: float = 0.0             # s: mpc.model lag predicts behind this actuator lag (core.model.Dynamics)
    disturbance: bool = False    # predict with the disturbance estimate d^ (estimation.disturbance)


def local_problem(cfg: SwarmConfig, uav_id: int, neighbours: tuple[int, ...] | None = None,
                  obstacles: int | None = None) -> LocalProblem:
    """UAV ``uav_id``'s LocalProblem from a SwarmConfig.

    ``neighbours`` instead of N_i and ``obstacles`` slots instead of the configuration's count, if given.
    """
    nbrs = cfg.graph.neighbours(uav_id) if neighbours is None else neighbours
    return LocalProblem(
        uav_id=uav_id, dt=cfg.dt, horizon=cfg.horizon, limits=cfg.limits, safety=cfg.safety,
        terminal_weight=cfg.terminal_weight, leader_link=leader_weight(cfg, uav_id),
        offset=cfg.uav(uav_id).offset,
        neighbour_ids=nbrs,
        neighbour_offsets=np.array([cfg.uav(j).offset for j in nbrs]).reshape(-1, 3),
        n_obstacles=len(cfg.obstacles) if obstacles is None else obstacles, solver=cfg.solver,
        constraints=cfg.constraints, lag=cfg.model.lag,
        disturbance=cfg.estimation.disturbance)


@dataclass(frozen=True)
class Surroundings:
    """A tick's formation slots and obstacle radii (core.scene), where they are not the problem's fixed ones."""

    slot: np.ndarray                  # x_ir(0..Np), (Np + 1, 6)
    neighbour_slots_sum: np.ndarray   # sum_j x_jr(0..Np) over N_i, (Np + 1, 6)
    radii: np.ndarray                 # (No,), m


NO_SLACK = (0.0, 0.0, 0.0, 0.0)
SOLVE_SUCCEEDED = 'Solve_Succeeded'   # sqpmethod's return status, the only one it gives with success set
_SOLVE_FAILED = 'nlpsol process failed'   # how a solver built with error_on_fail reports that it did not succeed
BUDGET_STATUS = 'time budget'   # how a solve stopped at mpc.solver.time_budget begins its status
STEP_TOO_SMALL = 'Search_Direction_Becomes_Too_Small'   # sqpmethod's stop on a primal step below min_step_size


@dataclass(frozen=True)
class Solution:
    ok: bool                 # flyable: converged (or stopped at the time budget, soft) and within (14e)
    inputs: np.ndarray       # (Np, 3)
    cost: float              # J_i(k), eq. (10), at these inputs
    status: str              # the solver's return status (or why the plan was refused)
    iterations: int
    solve_time: float        # s, wall time of the solver call
    slack: tuple[float, float, float, float] = NO_SLACK   # per SLACK_KINDS: the largest violation of x*(1..Np|k)


class _Deadline(ca.Callback):
    """The iteration callback that stops a solve at a wall-clock deadline (perf_counter s; inf = never).

    SQP and IPOPT both return their current iterate when it asks them to stop; every SQP iterate
    lies within the input bounds (14e), since each QP step keeps the variable bounds.
    """

    def __init__(self, name: str, n_x: int, n_g: int, n_p: int) -> None:
        ca.Callback.__init__(self)
        self._sizes = {'x': n_x, 'lam_x': n_x, 'g': n_g, 'lam_g': n_g, 'lam_p': n_p, 'f': 1}
        self.deadline = float('inf')
        self.hit = False
        self.calls = 0      # since the solve began: the solver calls it once before its first iteration and after each
        self.construct(name, {})

    def get_n_in(self) -> int:
        return int(ca.nlpsol_n_out())

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return str(ca.nlpsol_out(i))

    def get_name_out(self, i: int) -> str:
        return 'stop'

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self._sizes.get(str(ca.nlpsol_out(i)), 0), 1)

    def has_eval_buffer(self) -> bool:
        # called on the solver's own buffers: eval() has each iterate converted to DM first, which made
        # this callback about a quarter of a solve's time (bench/deadline_callback.py)
        return True

    def eval_buffer(self, arg: Any, res: Any) -> int:
        memoryview(res[0]).cast('B').cast('d')[0] = self._stop()
        return 0

    def eval(self, arg: Any) -> list[int]:
        return [self._stop()]

    def _stop(self) -> int:
        self.calls += 1
        if time.perf_counter() < self.deadline:
            return 0
        self.hit = True
        return 1


def _read_only(value: object) -> np.ndarray | None:
    """``value`` if it is a read-only array (its numbers cannot change while it is held), else None."""
    return value if isinstance(value, np.ndarray) and not value.flags.writeable else None


def _largest(terms: list[ca.SX]) -> ca.SX:
    """max{terms..., 0}: a slack on its bound (0 with no terms)."""
    return ca.fmax(ca.SX(0), ca.mmax(ca.vertcat(*terms))) if terms else ca.SX(0)   # 0 first: +0, not -0


def obstacle_margin(d: ca.SX, safety: Safety) -> ca.SX:
    """The argument of max{., 0} in eq. (9): exp(-(d - d_o,saf)/(d_det - d_o,saf) + 1) - 1, symbolic."""
    d_saf, d_det = safety.obstacle_distance, safety.detection_range
    return ca.exp(-(d - d_saf) / (d_det - d_saf) + 1.0) - 1.0


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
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


def solver_plugin(options: SolverOptions) -> tuple[str, dict[str, Any]]:
    """The CasADi nlpsol plugin and its options for a config.SolverOptions."""
    if options.backend == 'ipopt':
        return 'ipopt', {'error_on_fail': False, 'print_time': False, 'ipopt': {
            'print_level': 0, 'sb': 'yes', 'tol': options.tolerance,
            'constr_viol_tol': options.tolerance, 'max_iter': options.max_iterations}}
    qp_opts: dict[str, Any] = {'error_on_fail': False}
    if options.qpsol == 'qrqp':
        qp_opts.update({'print_iter': False, 'print_header': False, 'print_info': False})
    elif options.qpsol == 'qpoases':
        qp_opts.update({'printLevel': 'none', 'sparse': False})
    # sqp_lbfgs: a positive definite quasi-Newton Hessian where the exact one is indefinite (the soft speed
    # floor of a hovering UAV), so its QPs never need the convexification that at times fails
    hessian = {'hessian_approximation': 'limited-memory'} if options.backend == 'sqp_lbfgs' else {
        'hessian_approximation': 'exact', 'convexify_strategy': 'eigen-clip'}
    return 'sqpmethod', {
        'error_on_fail': False, 'print_time': False, 'print_header': False, 'print_iteration': False,
        'print_status': False, 'qpsol': options.qpsol, 'qpsol_options': qp_opts, **hessian,
        'max_iter': options.max_iterations, 'tol_pr': options.tolerance, 'tol_du': options.tolerance}


@dataclass(frozen=True)
class _Symbols:
    """The CasADi symbols of one local problem: decision inputs and the per-tick parameters."""

    x0: ca.SX                 # x_i(k)
    ref: ca.SX                # r(0..Np|k) of eq. (7), see LocalMPC.parameters()
    neighbours: list[ca.SX]   # the assumed positions p^_j(1..Np|k) of (14f), one 3 x Np matrix per j
    obstacles: ca.SX          # 2 x No (Np + 1): obstacle h's centre at step l in column l No + h
    radii: ca.SX              # No: each obstacle's radius, added to d_o,saf
    weight: ca.SX             # lambda
    inputs: ca.SX             # u(0..Np-1|k), 3 x Np
    extra: ca.SX              # the vehicle's: the actuators' acceleration a(k) (lag model), d^ (estimation)

    @property
    def parameters(self) -> ca.SX:
        return ca.vertcat(self.x0, ca.vec(self.ref), *[ca.vec(m) for m in self.neighbours], ca.vec(self.obstacles),
                          self.radii, self.weight, self.extra)


class InPlaceFunction:
    """A CasADi Function evaluated in place on numpy arrays (Function.buffer): no DM built or read per call.

    A call through Python converts every argument and result (about 35 us per Function); a buffer
    holds pointers to arrays kept here, so a call is the C work alone. Arguments are given flat, in
    CasADi's column-major order; the results returned are this object's own arrays (copy to keep).
    A Function with a sparse argument or result is called the ordinary way.
    """

    def __init__(self, fn: ca.Function, fixed: dict[str, np.ndarray] | None = None) -> None:
        """``fixed``: arguments by name set once here (a solver's bounds); a call gives the others, in order."""
        self.fn = fn
        self.kind = fn.class_name()     # 'Sqpmethod', 'Ipopt', 'SXFunction', ...
        fixed = fixed or {}
        self.dense = all(fn.nnz_in(i) == fn.numel_in(i) for i in range(fn.n_in())) and \
            all(fn.nnz_out(i) == fn.numel_out(i) for i in range(fn.n_out()))
        self.args = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self.res = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        self._buffer, self._eval = fn.buffer()
        for i, a in enumerate(self.args):
            self._buffer.set_arg(i, memoryview(a))     # type: ignore[call-arg,arg-type]  # the size: the view's
        for i, r in enumerate(self.res):
            self._buffer.set_res(i, memoryview(r))     # type: ignore[call-arg,arg-type]
        for name, value in fixed.items():
            self.args[fn.index_in(name)][:] = value
        fixed_at = {fn.index_in(name) for name in fixed}
        self._given = [a for i, a in enumerate(self.args) if i not in fixed_at]

    def argument(self, name: str) -> np.ndarray:
        """The array of argument ``name`` that every call passes (a fixed one is changed in place)."""
        return self.args[self.fn.index_in(name)]

    def share(self, index: int, array: np.ndarray) -> None:
        """Argument ``index`` read from ``array`` itself (another Function's result): a call given it copies nothing.

        A call given any other array copies that one into ``array``.
        """
        if not self.dense or array.dtype != np.float64 or not array.flags.c_contiguous or \
                array.size != self.fn.nnz_in(index):
            raise ValueError(f'argument {index} of {self.fn.name()} cannot be shared with that array')
        old, self.args[index] = self.args[index], array
        self._buffer.set_arg(index, memoryview(array))     # type: ignore[call-arg,arg-type]
        self._given = [array if a is old else a for a in self._given]

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        for mine, given in zip(self._given, args, strict=True):
            if mine is not given:
                mine[:] = given
        return self.evaluate()

    def evaluate(self) -> list[np.ndarray]:
        """A call on the arguments as they stand in ``args`` (written in place by the caller)."""
        if not self.dense:
            out = self.fn.call([ca.DM(a) for a in self.args])
            return [np.asarray(ca.densify(r)).ravel(order='F') for r in out]
        self._eval()
        return self.res

    def stats(self) -> dict[str, Any]:
        return dict(self._buffer.stats() if self.dense else self.fn.stats())


# a LocalMPC's own attributes; the rest is its shape's
_OWN = frozenset({'problem', 'form', '_offsets_sum', '_solver', '_rescue', '_budget_rescue', '_cost',
                  '_start_slacks', '_slack_report', '_prepare', '_report', '_held'})


def _shape_key(problem: LocalProblem, form: str) -> tuple[object, ...]:
    """What the CasADi functions and solvers of a local problem depend on.

    Not whose problem it is (its id and offsets enter as parameters): its neighbour count and all the
    rest; and the thread, as the deadline is set around each call.
    """
    return (threading.get_ident(), form, problem.dt, problem.horizon, problem.limits, problem.safety,
            problem.terminal_weight.tobytes(), problem.terminal_weight.shape, problem.leader_link,
            len(problem.neighbour_ids), problem.n_obstacles, problem.solver, problem.constraints, problem.lag,
            problem.disturbance)


class SolverShare:
    """The local problems of one run's agents in one process, built once per shape and shared.

    A 1000-UAV V has a handful of shapes, so its start builds a handful of solvers, not 3000. The
    agents' calls are one at a time, and each sets everything a call reads. Each agent still has its
    own memory of every Function (its own buffers): IPOPT carries what it learnt in one solve (MUMPS'
    pivot tolerance) into the next of the same memory, so a memory is never handed on. Every one made
    is kept until the share goes (with its run), or a later agent would inherit a dropped one's history.
    """

    def __init__(self) -> None:
        self.built: dict[tuple[object, ...], dict[str, Any]] = {}
        self.kept: list[InPlaceFunction] = []


class LocalMPC:
    """min J_i(k) (13) subject to (14a)-(14f) for one tracking UAV."""

    def __init__(self, problem: LocalProblem, form: str = 'epigraph', share: SolverShare | None = None) -> None:
        """``share``: the solvers built for this run's other agents (None: built for this one alone)."""
        if form not in FORMS:
            raise ValueError(f'form must be one of {FORMS}, got {form!r}')
        self.problem = problem
        self.form = form
        # sum_j x_jr: the one part of what is built that depends on whose problem it is, not on its shape
        self._offsets_sum = np.concatenate([problem.neighbour_offsets.sum(axis=0), np.zeros(3)])
        key = _shape_key(problem, form)
        built = share.built.get(key) if share is not None else None
        if built is None:
            self._build()
            if share is not None:
                share.built[key] = {k: v for k, v in vars(self).items() if k not in _OWN}
        else:
            vars(self).update(built)
        fixed = {**self._bounds, 'lam_x0': np.zeros(len(self._lbx)), 'lam_g0': np.zeros(len(self._lbg))}
        with _quiet_stdout():     # a memory's set-up prints qpOASES' banner
            self._solver = InPlaceFunction(self._solvers[0], fixed)
            self._rescue = None if self._solvers[1] is None else InPlaceFunction(self._solvers[1], fixed)
            self._budget_rescue = None if self._solvers[2] is None else InPlaceFunction(self._solvers[2], fixed)
        self._cost, self._start_slacks, self._slack_report, self._prepare, self._report = \
            (InPlaceFunction(f) for f in self._functions)
        # the read-only slots, neighbours' slots, radii and obstacles in the start's arguments now (prepare)
        self._held: list[np.ndarray | None] = [None, None, None, None]
        # the start's p and w0 are the solvers' p and x0, and p the other functions' too: a solve copies neither
        p, w0 = self._prepare.res
        for solver in (self._solver, self._rescue, self._budget_rescue):
            if solver is not None:
                solver.share(solver.fn.index_in('x0'), w0)
                solver.share(solver.fn.index_in('p'), p)
        for fn in (self._cost, self._start_slacks, self._slack_report):
            fn.share(1, p)
        self._report.share(2, p)
        if share is not None:
            share.kept += [f for f in (self._solver, self._rescue, self._budget_rescue) if f is not None]

    def _build(self) -> None:
        problem, form = self.problem, self.form
        n, n_nb, n_obs = problem.horizon, len(problem.neighbour_ids), problem.n_obstacles
        self._n, self._n_nb, self._n_obs = n, n_nb, n_obs
        self.dynamics = Dynamics(problem.dt, problem.lag)
        self._n_extra = INPUT_DIM * ((problem.lag > 0) + problem.disturbance)

        sym = self._symbols()
        x = self._predicted_states(sym)
        j_for = self._formation_cost(x, sym)
        margins = [[obstacle_margin(self._obstacle_distance(x[l], sym, l, h), problem.safety) for h in range(n_obs)]
                   for l in range(n + 1)]
        h_literal = [[ca.fmax(mg, 0) for mg in row] for row in margins]   # eq. (9)
        j_obs_literal = sum((sum(row, ca.SX(0)) for row in h_literal), ca.SX(0))   # eq. (12)
        cost_literal = j_for + sym.weight * j_obs_literal   # eq. (10)
        cost_fn = ca.Function('J', [sym.inputs, sym.parameters], [cost_literal])

        violations, kinds = self._violations(x, sym)
        soft = problem.constraints.soft
        # the slacks at their bounds and the slacks a plan used, taken in CasADi (max is exact): the
        # numbers cross into Python already reduced, not one per constraint
        exact = self._violations(x, sym, exact=True)[0]     # each in its own units (m/s, m), at any inputs
        report_fn = ca.Function('slack_report', [sym.inputs, sym.parameters],
                                [ca.vertcat(*[_largest([c for c, k in zip(exact, kinds, strict=True) if k == kind])
                                              for kind in range(len(SLACK_KINDS))])])
        sigma_bounds = self._sigma_bounds(violations, kinds) if soft else ca.SX(0, 1)
        # the slacks on their bounds at given inputs (the warm start's): each s_lh of the epigraph form on
        # max{g(d_lh), 0} (eq. 9), then each sigma on max{c, 0}, from the solver's own predicted states
        epigraph = [h_literal[l][h] for l in range(1, n + 1) for h in range(n_obs)] if form == 'epigraph' else []
        start_fn = ca.Function('slack_start', [sym.inputs, sym.parameters],
                               [ca.vertcat(ca.SX(0, 1), *epigraph, sigma_bounds)])
        if soft:
            g, lbg, ubg, sigma, penalty = self._soft_constraints(violations, kinds)
        else:
            g, lbg, ubg = self._physical_constraints(x, sym)
            sigma, penalty = ca.SX.sym('sigma', 0), ca.SX(0)
        self._n_phys = len(g)
        self._lbg_phys = np.array(lbg, dtype=float)
        self._ubg_phys = np.array(ubg, dtype=float)
        if form == 'epigraph':
            w, cost, n_s = self._epigraph(j_for, h_literal, margins, sym, g, lbg, ubg)
        else:
            w, cost, n_s = ca.vec(sym.inputs), cost_literal, 0
        self._n_s, self._n_sigma = n_s, sigma.numel()
        self._set_bounds(lbg, ubg)
        self._nlp = {'x': ca.vertcat(w, sigma), 'p': sym.parameters, 'f': cost + penalty, 'g': ca.vertcat(*g)}
        n_w = INPUT_DIM * n + n_s + self._n_sigma
        self._deadline = _Deadline('local_deadline', n_w, len(g), sym.parameters.numel())
        # eq. (10), the slacks on their bounds, the slacks used; a solve's start and its check, one call each
        self._functions = (cost_fn, start_fn, report_fn, self._prepare_function(sym, start_fn),
                           self._report_function(sym, report_fn, n_w, len(g)))
        self._solvers = self._build_solvers()

    def _prepare_function(self, sym: _Symbols, start_fn: ca.Function) -> ca.Function:
        """(what an agent holds at a tick) -> (the parameter vector, the warm start w0): LocalMPC.prepare.

        Its arguments, each as numpy holds it (C order, read here column-major): x_i(k); x_r(0..Np|k)
        and each neighbour's x^_j(0..Np|k), rows of 6; x_ir and sum_j x_jr along the horizon; the
        obstacles already step-major, their radii, lambda, the vehicle's extra; the guess u(0..Np-1).
        r(l) is built in the order of operations numpy used for it (b_i (x_r + x_ir) + N_i x_ir +
        sum_j x^_j - sum_j x_jr, the neighbours added one by one), so it is the same number.
        """
        n, n_nb, prob, lim = self._n, self._n_nb, self.problem, self.problem.limits
        leader = ca.SX.sym('leader', STATE_DIM, n + 1)
        assumed = ca.SX.sym('assumed', STATE_DIM, n_nb * (n + 1))
        slot = ca.SX.sym('slot', STATE_DIM, n + 1)
        slots_sum = ca.SX.sym('slots_sum', STATE_DIM, n + 1)
        guess = ca.SX.sym('guess', INPUT_DIM, n)
        blocks = [assumed[:, j * (n + 1):(j + 1) * (n + 1)] for j in range(n_nb)]
        ref = prob.leader_link * (leader + slot) + float(n_nb) * slot
        if blocks:
            total = blocks[0]
            for block in blocks[1:]:
                total = total + block
            ref = ref + total
        ref = ref - slots_sum
        p = ca.vertcat(sym.x0, ca.vec(ref), *[ca.vec(b[0:3, 1:]) for b in blocks], ca.vec(sym.obstacles),
                       sym.radii, sym.weight, sym.extra)
        inputs = ca.fmin(ca.fmax(guess, lim.input_min), lim.input_max)     # the guess within (14e)
        w0 = ca.vertcat(ca.vec(inputs), start_fn(inputs, p))
        return ca.Function('prepare', [sym.x0, leader, assumed, slot, slots_sum, sym.obstacles, sym.radii,
                                       sym.weight, sym.extra, guess], [ca.densify(p), ca.densify(w0)])

    def _report_function(self, sym: _Symbols, report_fn: ca.Function, n_w: int, n_g: int) -> ca.Function:
        """(w, g, p) of a solver call -> [sum of w, the worst violation of g, of (14e), the slacks used (4)].

        The sum is finite exactly where every entry of w is (the values are far from overflowing); the
        violations are what LocalMPC._run compares with FEASIBILITY_TOLERANCE, the slacks SLACK_KINDS'.
        """
        n, lim = self._n, self.problem.limits
        w, g = ca.SX.sym('w', n_w), ca.SX.sym('g', n_g)
        inputs = w[:INPUT_DIM * n]
        phys = g[:self._n_phys]     # one vector operation: a loop over the rows took 10 ms to build
        worst_g = _largest([ca.mmax(ca.fmax(ca.DM(self._lbg_phys) - phys, phys - ca.DM(self._ubg_phys)))]
                           if self._n_phys else [])
        worst_u = _largest([lim.input_min - ca.mmin(inputs), ca.mmax(inputs) - lim.input_max]) if n else ca.SX(0)
        slacks = report_fn(ca.reshape(inputs, INPUT_DIM, n), sym.parameters)
        return ca.Function('report', [w, g, sym.parameters],
                           [ca.densify(ca.vertcat(ca.sum1(w), worst_g, worst_u, slacks))])

    def _symbols(self) -> _Symbols:
        n, prob = self._n, self.problem
        return _Symbols(x0=ca.SX.sym('x0', STATE_DIM), ref=ca.SX.sym('r', STATE_DIM, n + 1),
                        neighbours=[ca.SX.sym(f'p{j}', 3, n) for j in prob.neighbour_ids],
                        obstacles=ca.SX.sym('obs', 2, self._n_obs * (n + 1)), radii=ca.SX.sym('rad', self._n_obs),
                        weight=ca.SX.sym('lam'),
                        inputs=ca.SX.sym('u', INPUT_DIM, n), extra=ca.SX.sym('extra', self._n_extra))

    def _predicted_states(self, sym: _Symbols) -> list[ca.SX]:
        """x(0..Np|k) as expressions of x_i(k) and the inputs (and of a(k), d^ where the model has them)."""
        x = [sym.x0]                                        # eq. (14a)
        if not self._n_extra:
            a, b = system_matrices(self.problem.dt)
            for l in range(self._n):
                x.append(ca.mtimes(a, x[l]) + ca.mtimes(b, sym.inputs[:, l]))   # eq. (14b)
            return x
        lag = self.problem.lag > 0
        acc = sym.extra[0:3] if lag else ca.SX.zeros(3)
        d = sym.extra[3 * lag:3 * lag + 3] if self.problem.disturbance else ca.SX.zeros(3)
        p, v = sym.x0[0:3], sym.x0[3:6]
        for l in range(self._n):                            # eq. (14b) with the vehicle's model (core.model)
            p, v, acc = self.dynamics.step(p, v, acc, sym.inputs[:, l], d)
            x.append(ca.vertcat(p, v))
        return x

    def _formation_cost(self, x: list[ca.SX], sym: _Symbols) -> ca.SX:
        """J_i,for(k) of eq. (11) over the formation errors z_i(l|k) of eq. (7)."""
        gain = self.problem.leader_link + self._n_nb    # b_i + N_i

        def z(l: int) -> ca.SX:
            # eq. (7): b_i (x - x_r - x_ir) + sum_j (x - x_ir - x^_j + x_jr) = (b_i + N_i) x - r
            return gain * x[l] - sym.ref[:, l]

        j_for: ca.SX = ca.SX(0)                             # eq. (11)
        for l in range(self._n):
            zl = z(l)
            j_for = j_for + ca.dot(zl, zl)
        zn = z(self._n)
        return j_for + ca.mtimes([zn.T, ca.DM(self.problem.terminal_weight), zn])

    def _obstacle_distance(self, x: ca.SX, sym: _Symbols, l: int, h: int) -> ca.SX:
        """d_ih(l|k): the horizontal distance of the predicted position to obstacle h's surface at step l."""
        dp = x[0:2] - sym.obstacles[:, l * self._n_obs + h]
        return ca.sqrt(ca.dot(dp, dp)) - sym.radii[h]

    def _physical_constraints(self, x: list[ca.SX], sym: _Symbols) -> tuple[list[ca.SX], list[float], list[float]]:
        """(14c), (14d), (14f) at l = 1..Np (x(0|k) is given), as g with its bounds."""
        lim, saf = self.problem.limits, self.problem.safety
        g: list[ca.SX] = []
        lbg: list[float] = []
        ubg: list[float] = []
        for l in range(1, self._n + 1):
            v, pos = x[l][3:6], x[l][0:3]
            g.append(ca.dot(v, v))                          # eq. (14c), squared (smooth)
            lbg.append(lim.speed_min ** 2)
            ubg.append(lim.speed_max ** 2)
            g.append(pos[2])                                # eq. (14d)
            lbg.append(lim.height_min)
            ubg.append(lim.height_max)
            for m in sym.neighbours:                        # eq. (14f), squared
                dp = pos - m[:, l - 1]
                g.append(ca.dot(dp, dp))
                lbg.append(saf.inter_uav_distance ** 2)
                ubg.append(ca.inf)
        return g, lbg, ubg

    def _violations(self, x: list[ca.SX], sym: _Symbols, exact: bool = False) -> tuple[list[ca.SX], list[int]]:
        """Each state and safety constraint at l = 1..Np as c(x) <= 0, in the units of its kind (m/s, m).

        For the NLP squared norms keep them smooth: (|v|^2 - V_max^2) / (2 V_max) is the speed excess
        to first order (its gradient does not blow up at v = 0 or d = 0). ``exact``: the norms
        themselves (V_min - |v|, d_c,saf - d, ...), to report a plan's violations. The kind of each
        is its index in SLACK_KINDS.
        """
        lim, saf = self.problem.limits, self.problem.safety
        c: list[ca.SX] = []
        kinds: list[int] = []

        def add(kind: str, expr: ca.SX) -> None:
            c.append(expr)
            kinds.append(SLACK_KINDS.index(kind))

        def below(bound: float | ca.SX, squared: ca.SX) -> ca.SX:    # bound - |.| > 0 where violated
            return bound - ca.sqrt(squared) if exact else (bound ** 2 - squared) / (2 * bound)
        for l in range(1, self._n + 1):
            v, pos = x[l][3:6], x[l][0:3]
            vv = ca.dot(v, v)
            add('speed', -below(lim.speed_max, vv))                                 # eq. (14c)
            if lim.speed_min > 0:
                add('speed', below(lim.speed_min, vv))
            add('height', pos[2] - lim.height_max)                                   # eq. (14d)
            add('height', lim.height_min - pos[2])
            if saf.inter_uav_distance > 0:
                for m in sym.neighbours:                                            # eq. (14f)
                    dp = pos - m[:, l - 1]
                    add('inter_uav', below(saf.inter_uav_distance, ca.dot(dp, dp)))
            if saf.obstacle_distance > 0:
                for h in range(self._n_obs):                                        # d_o,saf of eq. (9)
                    dp = pos[0:2] - sym.obstacles[:, l * self._n_obs + h]
                    add('obstacle', below(saf.obstacle_distance + sym.radii[h], ca.dot(dp, dp)))
        return c, kinds

    def _sigma_bounds(self, violations: list[ca.SX], kinds: list[int]) -> ca.SX:
        """max{c, 0} per predicted step and kind, in the order of the soft problem's sigma (step-major)."""
        if not self._n:
            return ca.SX(0, 1)
        per_step = len(violations) // self._n
        step_kinds = sorted(set(kinds[:per_step]))
        return ca.vertcat(*[_largest([violations[l * per_step + i] for i in range(per_step)
                                      if kinds[l * per_step + i] == kind])
                            for l in range(self._n) for kind in step_kinds])

    def _soft_constraints(self, violations: list[ca.SX], kinds: list[int]) -> tuple[
            list[ca.SX], list[float], list[float], ca.SX, ca.SX]:
        """c(x) <= sigma with sigma >= 0: one sigma per predicted step and kind, and its exact penalty."""
        per_step = len(violations) // self._n
        step_kinds = sorted(set(kinds[:per_step]))
        sigma = ca.SX.sym('sigma', self._n * len(step_kinds))
        g, lbg, ubg = [], [], []
        for n, c in enumerate(violations):
            l, kind = n // per_step, kinds[n]
            g.append(c - sigma[l * len(step_kinds) + step_kinds.index(kind)])
            lbg.append(-ca.inf)
            ubg.append(0.0)
        weights = self.problem.constraints
        penalty = weights.l1_weight * ca.sum1(sigma) + weights.l2_weight * ca.sumsqr(sigma)
        return g, lbg, ubg, sigma, penalty

    def _epigraph(self, j_for: ca.SX, h_literal: list[list[ca.SX]], margins: list[list[ca.SX]], sym: _Symbols,
                  g: list[ca.SX], lbg: list[float], ubg: list[float]) -> tuple[ca.SX, ca.SX, int]:
        """The smooth form of eq. (9): one slack s_lh >= max{g(d_lh), 0} per step and obstacle (appended to g)."""
        n, n_obs = self._n, self._n_obs
        s = ca.SX.sym('s', max(n_obs * n, 0))
        j_obs = sum(h_literal[0], ca.SX(0))             # l = 0: no decision variable in it
        for l in range(1, n + 1):
            for h in range(n_obs):
                sl = s[(l - 1) * n_obs + h]
                j_obs = j_obs + sl
                g.append(sl - margins[l][h])           # s_lh >= g(d_lh), and s_lh >= 0 in the bounds
                lbg.append(0.0)
                ubg.append(ca.inf)
        return ca.vertcat(ca.vec(sym.inputs), s), j_for + sym.weight * j_obs, s.numel()

    def _set_bounds(self, lbg: list[float], ubg: list[float]) -> None:
        lim, n, n_s = self.problem.limits, self._n, self._n_s + self._n_sigma
        self._lbx = np.concatenate([np.full(INPUT_DIM * n, lim.input_min), np.zeros(n_s)])   # eq. (14e)
        self._ubx = np.concatenate([np.full(INPUT_DIM * n, lim.input_max), np.full(n_s, np.inf)])
        self._lbg = np.array(lbg, dtype=float)
        self._ubg = np.array(ubg, dtype=float)
        self._bounds = {'lbx': self._lbx, 'ubx': self._ubx, 'lbg': self._lbg, 'ubg': self._ubg}

    def _build_solvers(self) -> tuple[ca.Function, ca.Function | None, ca.Function | None]:
        """The solver of the configured backend, the rescue backend's tried when it fails, and the budget rescue's."""
        solver_options = self.problem.solver

        def build(name: str, backend: str) -> ca.Function | None:
            if not backend or (name and backend == solver_options.backend):    # a rescue by the failed solver: none
                return None
            plugin, options = solver_plugin(replace(solver_options, backend=backend))
            # SQP raises when it does not succeed, so a solve that returns succeeded: its stats() (a dictionary
            # of ~30 entries brought into Python, ~10 % of a solve) are read only after a failure (LocalMPC._call)
            return ca.nlpsol(f'local{name}', plugin, self._nlp,
                             dict(options, iteration_callback=self._deadline, error_on_fail=plugin == 'sqpmethod'))
        with _quiet_stdout():
            solver = build('', solver_options.backend)
            assert solver is not None
            return (solver, build('_rescue', solver_options.rescue),
                    build('_budget_rescue', solver_options.budget_rescue))

    def parameters(self, x0: np.ndarray, leader: np.ndarray, neighbours: np.ndarray, obstacles: np.ndarray,
                   weight: float, acceleration: np.ndarray | None = None,
                   disturbance: np.ndarray | None = None, surroundings: Surroundings | None = None) -> np.ndarray:
        """The parameter vector of one solve (column-major, as ca.vec): see ``prepare``."""
        return self.prepare(x0, leader, neighbours, obstacles, weight, None, acceleration, disturbance,
                            surroundings)[0].copy()

    def prepare(self, x0: np.ndarray, leader: np.ndarray, neighbours: np.ndarray, obstacles: np.ndarray,
                weight: float, guess: np.ndarray | None = None, acceleration: np.ndarray | None = None,
                disturbance: np.ndarray | None = None,
                surroundings: Surroundings | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The parameter vector p of one solve and its warm start w0, in one CasADi call (own arrays: copy to keep).

        r(l) = b_i (x_r(l) + x_ir) + sum_j (x_ir + x^_j(l) - x_jr), so that z_i(l) = (b_i + N_i) x_i(l) - r(l)
        is eq. (7); only their positions p^_j(1..Np) enter (14f). Fewer numbers cross into CasADi.
        ``obstacles``: (No, 2) fixed centres, or (No, Np + 1, 2) along the horizon (moving ones);
        ``surroundings``: the slots and radii of a scene (core.scene), else the problem's offsets and radius 0.
        ``guess``: u(0..Np-1) (Np, 3), clipped to (14e) for w0, whose slacks are on their bounds there
        (None: zeros). No Python array per horizon point is made: the arguments are written in place.
        """
        n, prob, fn = self._n, self.problem, self._prepare
        args = fn.args
        args[0][:] = np.asarray(x0, dtype=float).ravel()
        args[1][:] = np.asarray(leader, dtype=float).ravel()
        args[2][:] = np.asarray(neighbours, dtype=float).ravel()
        # the scene's slots, radii and obstacles are read-only arrays it hands out again while they hold
        # (core.scene): the very arrays written last time are in place already
        held = self._held
        if surroundings is None:
            slot, slots_sum = args[3].reshape(n + 1, STATE_DIM), args[4].reshape(n + 1, STATE_DIM)
            slot[:, :3], slot[:, 3:] = prob.offset, 0.0
            slots_sum[:] = self._offsets_sum
            args[6][:] = 0.0
            held[0:3] = None, None, None
        elif not (surroundings.slot is held[0] and surroundings.neighbour_slots_sum is held[1] and
                  surroundings.radii is held[2]):
            args[3].reshape(n + 1, STATE_DIM)[:] = surroundings.slot
            args[4].reshape(n + 1, STATE_DIM)[:] = surroundings.neighbour_slots_sum
            args[6][:] = np.asarray(surroundings.radii, dtype=float).ravel()
            held[0:3] = (_read_only(surroundings.slot), _read_only(surroundings.neighbour_slots_sum),
                         _read_only(surroundings.radii))
        if obstacles is not held[3]:
            obstacles = np.asarray(obstacles, dtype=float)
            placed = args[5].reshape(n + 1, self._n_obs, 2)
            if obstacles.ndim == 3:      # (No, Np + 1, 2) -> step-major, as the symbols' columns
                placed[:] = obstacles.reshape(self._n_obs, n + 1, 2).transpose(1, 0, 2)
            else:
                placed[:] = obstacles.reshape(self._n_obs, 2)
            held[3] = _read_only(obstacles)
        args[7][0] = weight
        extra, at = args[8], 0
        if prob.lag > 0:       # the actuators' acceleration a(k) (0: not known yet)
            extra[0:3] = 0.0 if acceleration is None else np.asarray(acceleration, dtype=float)
            at = 3
        if prob.disturbance:   # d^ (0: no estimate yet)
            extra[at:at + 3] = 0.0 if disturbance is None else np.asarray(disturbance, dtype=float)
        args[9][:] = 0.0 if guess is None else np.asarray(guess, dtype=float).ravel()
        p, w0 = fn.evaluate()
        return p, w0

    @_interruptible
    def cost(self, x0: np.ndarray, inputs: np.ndarray, leader: np.ndarray, neighbours: np.ndarray,
             obstacles: np.ndarray, weight: float, acceleration: np.ndarray | None = None,
             disturbance: np.ndarray | None = None, surroundings: Surroundings | None = None) -> float:
        """J_i(k) of eq. (10) (literal form) at the given inputs."""
        p = self.parameters(x0, leader, neighbours, obstacles, weight, acceleration, disturbance, surroundings)
        return float(self._cost(np.asarray(inputs, dtype=float).ravel(), p)[0][0])

    @_interruptible
    def solve(self, x0: np.ndarray, leader: np.ndarray, neighbours: np.ndarray, obstacles: np.ndarray,
              weight: float, guess: np.ndarray, budget: float | None = None, acceleration: np.ndarray | None = None,
              disturbance: np.ndarray | None = None, surroundings: Surroundings | None = None) -> Solution:
        """Solve (13)-(14) warm-started at the inputs ``guess`` (Np, 3).

        ``acceleration``, ``disturbance``: a(k) of mpc.model lag and d^ of estimation.disturbance.
        ``budget``: s of wall time for the solve and its rescue together (mpc.solver.time_budget in
        real time; None, as in the simulator and at --rate max, leaves the result to the numbers alone).
        At the budget the solver stops (status 'time budget: ...'); with soft constraints its iterate
        is flown if it lies within (14e) and beats the shifted previous plan in the soft objective,
        otherwise the solve failed and the agent flies the shifted plan. Under a budget a failed solve
        is first tried again by the budget rescue backend (mpc.solver.budget_rescue, cheap); the rescue
        backend is not started once mpc.solver.rescue_start of the budget is gone.
        """
        n = self._n
        p, w0 = self.prepare(x0, leader, neighbours, obstacles, weight, guess, acceleration, disturbance, surroundings)
        start = time.perf_counter()
        self._deadline.deadline = float('inf') if budget is None else start + budget
        self._deadline.hit = False
        ok, inputs, status, iterations, cost, slack = self._run(self._solver, w0, p)
        if not ok and budget is not None and self._budget_rescue is not None and not self._deadline.hit:
            first = status
            ok, inputs, status, more, cost, slack = self._run(self._budget_rescue, w0, p)
            iterations += more
            status = f'{first}; budget rescue {self.problem.solver.budget_rescue}: {status}'
        if not ok and self._rescue is not None and not self._deadline.hit:
            rescue = self.problem.solver.rescue
            used = time.perf_counter() - start
            # a rescue started with little of the budget left would only overrun it (IPOPT's set-up alone takes ms)
            if budget is not None and used > self.problem.solver.rescue_start * budget:
                status = f'{status}; rescue {rescue} not started ({used * 1e3:.1f} ms of the time budget gone)'
            else:
                first = status
                ok, inputs, status, more, cost, slack = self._run(self._rescue, w0, p)
                iterations += more
                status = f'{first}; rescue {rescue}: {status}'
        elapsed = time.perf_counter() - start
        if self._deadline.hit:
            status = f'{BUDGET_STATUS}: stopped after {elapsed * 1e3:.1f} ms; {status}'
        if not ok:   # the optimal value of a failed solve means nothing: evaluate eq. (10) itself
            cost = float(self._cost(inputs.ravel(), p)[0][0]) if np.all(np.isfinite(inputs)) else float('nan')
        if not ok or slack is None:     # the guess's (w0's inputs, within (14e)), or a clipped solution's
            slack = self.slack(inputs if ok else w0[:INPUT_DIM * n], p)
        return Solution(ok=ok, inputs=inputs, cost=cost, status=status, iterations=iterations,
                        solve_time=elapsed, slack=slack)

    def _merit(self, inputs: np.ndarray, p: np.ndarray) -> float:
        """The soft problem's objective at ``inputs`` with each slack on its bound: J_i(k) of eq. (10) + penalty."""
        inputs = np.clip(np.asarray(inputs, dtype=float), self.problem.limits.input_min, self.problem.limits.input_max)
        sigma = self._sigma(inputs, p)
        weights = self.problem.constraints
        return float(self._cost(inputs.ravel(), p)[0][0]) + weights.l1_weight * float(sigma.sum()) + \
            weights.l2_weight * float((sigma ** 2).sum())

    @_interruptible
    def slack(self, inputs: np.ndarray, p: np.ndarray) -> tuple[float, float, float, float]:
        """The largest violation per SLACK_KINDS of the states that ``inputs`` predict (0 where none)."""
        out = self._slack_report(np.asarray(inputs, dtype=float).ravel(), p)[0]
        return (float(out[0]), float(out[1]), float(out[2]), float(out[3]))

    def _sigma(self, inputs: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The soft problem's slacks on their bounds at ``inputs``: max{c, 0} per predicted step and kind.

        The slack function's own array (copy to keep).
        """
        return self._start_slacks(inputs.ravel(), p)[0][self._n_s:].reshape(self._n, -1)

    def _call(self, solver: InPlaceFunction, w0: np.ndarray,
              p: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict[str, Any], float]:
        """One solver call: the solution w, the constraints g at it (the solver's arrays), its stats, the objective."""
        deadline = self._deadline
        deadline.calls = 0
        try:
            solver(w0, p)
            raised = False
        except RuntimeError as exc:     # error_on_fail (SQP): it did not succeed; its results are written all the same
            if _SOLVE_FAILED not in str(exc) or _interruption(exc) is not None:
                raise
            raised = True
        x, f, g = solver.res[:3]       # nlpsol's results: x, f, g, lam_x, lam_g, lam_p
        if not raised and solver.kind == 'Sqpmethod':     # built with error_on_fail: it succeeded
            stats: dict[str, Any] = {'success': True, 'return_status': SOLVE_SUCCEEDED,
                                     'iter_count': deadline.calls - 1}
        else:
            try:
                stats = solver.stats()
            except RuntimeError as exc:   # sqpmethod can fail to report on some failed solves
                stats = {'success': False, 'return_status': f'no solver status ({str(exc).splitlines()[-1]})'}
        return x, g, stats, float(f[0])

    def _continue(self, solver: InPlaceFunction, w: np.ndarray, p: np.ndarray,
                  stats: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, dict[str, Any], float]:
        """SQP once more from where it stopped on a too small step, with the multipliers it had reached.

        sqpmethod stops when its primal step is below min_step_size even while its multipliers are still
        far off: at tick 0 of the paper (the zero guess already optimal) it stopped after one step of
        ~5e-16 with a dual infeasibility of 3.6e3, and IPOPT then took ~4 ms to find the same inputs.
        Started again from its own iterate and multipliers it converges in one or two iterations.
        """
        # x0 is the start's w0 (LocalMPC.__init__), which a rescue starts from again: given back after
        x0, lam_x0, lam_g0 = solver.argument('x0'), solver.argument('lam_x0'), solver.argument('lam_g0')
        start = x0.copy(), lam_x0.copy(), lam_g0.copy()
        lam_x0[:], lam_g0[:] = solver.res[3], solver.res[4]     # lam_x, lam_g of the call that stopped
        try:
            w, g_all, again, objective = self._call(solver, w, p)
        finally:
            x0[:], lam_x0[:], lam_g0[:] = start
        iterations = int(stats.get('iter_count', 0)) + int(again.get('iter_count', 0))
        return w, g_all, {**again, 'iter_count': iterations,
                          'return_status': f"{STEP_TOO_SMALL}; continued: {again.get('return_status', 'unknown')}"}, \
            objective

    def _run(self, solver: InPlaceFunction, w0: np.ndarray,
             p: np.ndarray) -> tuple[bool, np.ndarray, str, int, float, tuple[float, float, float, float] | None]:
        """One solver's answer: flyable, inputs, status, iterations, J_i(k), the slacks used (None: clipped)."""
        n = self._n
        w, g_all, stats, objective = self._call(solver, w0, p)
        if stats.get('return_status') == STEP_TOO_SMALL and solver.dense and not self._deadline.hit:
            w, g_all, stats, objective = self._continue(solver, w, p, stats)
        total, worst_g, worst_u, *used = self._report(w, g_all, p)[0].tolist()
        finite = math.isfinite(total)
        slack: tuple[float, float, float, float] | None = (used[0], used[1], used[2], used[3])
        inputs = w[:INPUT_DIM * n].reshape(n, INPUT_DIM).copy()     # w is the solver's: the next solve writes it
        status = str(stats.get('return_status', 'unknown'))
        # soft, under a time budget: sqpmethod at times reports Solve_Succeeded with success unset
        # (SOLVER_RET_UNKNOWN); its tolerances were met and with only box bounds hard its iterate is flyable,
        # where a rescue would cost the budget. Without a budget (simulator, --rate max) the rescue decides,
        # as it does for the hard problem, so those runs keep the hard problem's optimum.
        converged = bool(stats.get('success', False)) or (
            self._n_sigma > 0 and status.endswith('Solve_Succeeded') and self._deadline.deadline < float('inf'))
        # soft: an iterate stopped at the budget is an answer (every constraint but (14e) has a slack) if it
        # is better than the shifted previous plan it started from, in the soft problem's own objective
        stopped = self._deadline.hit and self._n_sigma > 0 and finite
        if stopped and not self._merit(inputs, p) < self._merit(w0[:INPUT_DIM * n].reshape(n, INPUT_DIM), p):
            stopped, status = False, f'{status} (its iterate is no better than the shifted previous plan)'
        ok = (converged or stopped) and finite
        if ok:
            # worst_g: over (14c), (14d), (14f) (hard), or c(x) - sigma <= 0 (soft), at the solution
            lim = self.problem.limits
            # soft: c(x) - sigma <= 0 off by round-off is no violation (the slack reported is the exact one)
            if worst_u > FEASIBILITY_TOLERANCE or (converged and not self._n_sigma and worst_g > FEASIBILITY_TOLERANCE):
                ok, status = False, f'{status} (violates (14) by {max(worst_g, worst_u):.3g})'
            elif worst_u > 0:   # round-off beyond the box of (14e) (~1e-14) is clipped so the flown input is exact
                inputs = np.clip(inputs, lim.input_min, lim.input_max)
                slack = None
        if self._n_sigma:     # the objective less the slacks' penalty
            sigma, weights = w[-self._n_sigma:], self.problem.constraints
            # np.add.reduce is sigma.sum() without its Python wrapper, np.dot sigma @ sigma: the same numbers
            objective -= weights.l1_weight * float(np.add.reduce(sigma)) + \
                weights.l2_weight * float(np.dot(sigma, sigma))
        # at the optimum s = max{g, 0}, so the solver's objective is J_i(k) of eq. (10)
        return ok, inputs, status, int(stats.get('iter_count', 0)), objective, slack
