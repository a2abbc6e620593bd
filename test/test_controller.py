"""The local MPC: the smooth epigraph form equals the literal eq. (9), and failures never fly garbage."""
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from uav_dmpc.core import controller
from uav_dmpc.core.agent import TrackingAgent
from uav_dmpc.core.config import SolverOptions, load_config
from uav_dmpc.core.controller import LocalMPC
from uav_dmpc.core.leader import Leader
from uav_dmpc.core.model import assumed_trajectory, rollout
from uav_dmpc.core.simulator import Simulator


@pytest.fixture(scope='module')
def cfg(repo):
    return load_config(repo / 'config' / 'paper.yaml')


@pytest.fixture(scope='module')
def obstacle_problems(cfg):
    """Solves of the paper run in which the horizon comes within d_det of an obstacle."""
    sim = Simulator(cfg)
    log = sim.record_solves()
    sim.run(80)
    found = []
    for i, args, sol in log:
        states = rollout(args[0], sol.inputs, cfg.dt)
        if np.linalg.norm(states[:, None, :2] - cfg.obstacles[None], axis=2).min() < cfg.safety.detection_range:
            found.append((i, args))
    assert len(found) > 20
    return found


def test_epigraph_form_has_the_literal_optimum(cfg, obstacle_problems):
    tight = replace(cfg.solver, backend='ipopt', rescue='', tolerance=1e-10)
    compared = 0
    solvers = {}
    for i, args in obstacle_problems:
        if i not in solvers:
            problem = replace(TrackingAgent(cfg, i).problem, solver=tight)
            solvers[i] = LocalMPC(problem, form='epigraph'), LocalMPC(problem, form='literal')
        smooth, literal = (s.solve(*args) for s in solvers[i])
        assert smooth.ok, smooth.status
        if not literal.ok:
            continue    # the kink may stall IPOPT: that is why the epigraph form exists
        compared += 1
        assert smooth.cost == pytest.approx(literal.cost, rel=1e-6, abs=1e-8)
        np.testing.assert_allclose(smooth.inputs, literal.inputs, atol=1e-4)
    assert compared >= 5


def test_sqp_backend_matches_tight_ipopt(cfg, obstacle_problems):
    tight = replace(cfg.solver, backend='ipopt', rescue='', tolerance=1e-10)
    for i, args in obstacle_problems[::5]:
        problem = TrackingAgent(cfg, i).problem
        ref = LocalMPC(replace(problem, solver=tight)).solve(*args)
        fast = LocalMPC(problem).solve(*args)
        assert ref.ok and fast.ok
        x0 = args[0]
        err = np.abs(rollout(x0, fast.inputs, cfg.dt)[:, :3] - rollout(x0, ref.inputs, cfg.dt)[:, :3]).max()
        assert err < 1e-4


def neighbour_inputs(cfg, agent):
    leader = Leader(cfg.leader_initial_state, cfg.dt, cfg.horizon).plan(0).states
    from uav_dmpc.core.model import zero_input_prediction
    return leader, {j: zero_input_prediction(cfg.uav(j).initial_state, cfg.horizon, cfg.dt)
                    for j in agent.neighbour_ids}


def test_failed_solve_flies_the_shifted_previous_plan(cfg):
    agent = TrackingAgent(cfg, 3)
    leader, assumed = neighbour_inputs(cfg, agent)
    first = agent.plan(0, leader, assumed)
    assert first.status == 'ok'
    agent.advance()
    agent.mpc = LocalMPC(replace(agent.problem, solver=SolverOptions('ipopt', max_iterations=1)))
    second = agent.plan(1, assumed_trajectory(leader, cfg.dt), assumed)
    assert second.status == 'fallback' and second.fallback_count == 1
    assert 'Maximum' in second.solver_status
    np.testing.assert_array_equal(second.inputs[:-1], first.inputs[1:])
    np.testing.assert_array_equal(second.inputs[-1], 0)
    np.testing.assert_allclose(second.states, assumed_trajectory(first.states, cfg.dt), atol=1e-12)
    assert np.isfinite(second.cost)


@pytest.mark.parametrize('mode', ['hard', 'soft'])
def test_infeasible_problem_never_returns_nan_or_unsafe_input(cfg, mode):
    cfg = replace(cfg, constraints=replace(cfg.constraints, mode=mode))
    agent = TrackingAgent(cfg, 3)
    leader, assumed = neighbour_inputs(cfg, agent)
    # the neighbours 'assumed' 0.3 m beside UAV 3 for the whole horizon: (14f) cannot hold
    own = rollout(agent.state, np.zeros((cfg.horizon, 3)), cfg.dt)
    beside = own + np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0])
    assumed = {j: beside.copy() for j in assumed}
    plan = agent.plan(0, leader, assumed)
    assert np.all(np.isfinite(plan.inputs)) and np.all(np.isfinite(plan.states))
    assert np.all(plan.inputs >= cfg.limits.input_min) and np.all(plan.inputs <= cfg.limits.input_max)
    if mode == 'hard':
        assert plan.status == 'fallback'
    else:   # always an answer: the best it can do, and the slack it needed, never silent
        assert plan.status == 'ok', plan.solver_status
        speed, height, inter_uav, obstacle = plan.slack
        assert 0 < inter_uav <= cfg.safety.inter_uav_distance and max(speed, height, obstacle) < 1e-9
        # it moves away from where the neighbours are assumed to be: the gap opens over the horizon
        gaps = np.linalg.norm(plan.states[1:, :3] - beside[1:, :3], axis=1)
        assert gaps[0] > 0.3 and np.all(np.diff(gaps) > 0), gaps


class _StopInside(ca.Callback):
    """A CasADi function shaped like ``like`` whose evaluation is interrupted, as by a stop signal's handler."""

    def __init__(self, like: ca.Function) -> None:
        ca.Callback.__init__(self)
        self._like = like
        self.construct('stop_inside', {})

    def get_n_in(self) -> int:
        return self._like.n_in()

    def get_n_out(self) -> int:
        return self._like.n_out()

    def get_sparsity_in(self, i):
        return self._like.sparsity_in(i)

    def get_sparsity_out(self, i):
        return self._like.sparsity_out(i)

    def eval(self, arg):
        raise KeyboardInterrupt('SIGTERM')


@pytest.mark.parametrize('evaluation', ['_prepare', '_report', '_cost'])
def test_a_stop_signal_inside_any_casadi_call_of_a_solve_is_raised_as_the_interruption(cfg, evaluation):
    # CasADi reports the handler's exception as a RuntimeError: outside the solver call itself
    # (the start, the check of the answer, eq. (10)) it once came out as a traceback instead of exit 143
    agent = TrackingAgent(replace(cfg, constraints=replace(cfg.constraints, mode='soft')), 3)
    leader, assumed = neighbour_inputs(cfg, agent)
    mpc = agent.mpc
    # as a solve calls it
    setattr(mpc, evaluation, controller.InPlaceFunction(_StopInside(getattr(mpc, evaluation).fn)))
    with pytest.raises(KeyboardInterrupt):
        if evaluation == '_cost':     # eq. (10) is evaluated on its own for a fallback's record
            mpc.cost(agent.state, np.zeros((cfg.horizon, 3)), agent.reference(0, leader, ()),
                     np.array([assumed[j] for j in agent.neighbour_ids]), cfg.obstacles, agent.weight)
        else:
            agent.plan(0, leader, assumed)


def test_a_solve_that_returns_reports_the_solvers_own_status_and_iterations(cfg, monkeypatch):
    # SQP raises when it fails (error_on_fail), so a call that returns is read without stats(): the status
    # and iteration count it is given must be the ones stats() holds, or every plan's record would lie
    seen = []
    call = LocalMPC._call

    def checked(self, solver, w0, p):
        w, g, stats, objective = call(self, solver, w0, p)
        seen.append((dict(stats), {k: solver.stats().get(k) for k in ('success', 'return_status', 'iter_count')}))
        return w, g, stats, objective
    monkeypatch.setattr(LocalMPC, '_call', checked)
    scenario = replace(cfg, constraints=replace(cfg.constraints, mode='hard'))   # fails, continues and rescues too
    Simulator(scenario.with_overrides(ticks=40)).run()
    succeeded = [(mine, theirs) for mine, theirs in seen if mine.get('success')]
    assert len(succeeded) > 300 and len(seen) > len(succeeded)
    for mine, theirs in seen:
        assert {k: mine.get(k) for k in theirs} == theirs


def test_an_argument_shared_with_another_array_reads_it_and_takes_any_other_array_given():
    x, y = ca.SX.sym('x', 3), ca.SX.sym('y', 2)
    fn = controller.InPlaceFunction(ca.Function('f', [x, y], [ca.vertcat(ca.sum1(x), y[0] * y[1])]))
    source = np.array([1.0, 2.0, 3.0])
    fn.share(0, source)
    assert fn(source, np.array([2.0, 5.0]))[0].tolist() == [6.0, 10.0]
    source[:] = 4.0                         # read where it lies: no copy taken
    assert fn.evaluate()[0].tolist() == [12.0, 10.0]
    assert fn(np.zeros(3), np.array([1.0, 1.0]))[0].tolist() == [0.0, 1.0]
    assert source.tolist() == [0.0, 0.0, 0.0]    # another array given is written into the shared one
    with pytest.raises(ValueError, match='cannot be shared'):
        fn.share(1, np.zeros(3))
