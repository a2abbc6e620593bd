"""Issue 16: always an answer. Soft constraints keep the paper's optimum and engage from any state."""
from dataclasses import replace

import numpy as np
import pytest

from uav_dmpc.core.checks import ticks_outside
from uav_dmpc.core.config import load_config
from uav_dmpc.core.simulator import Simulator

TOL = 1e-6   # m, m/s: inside a constraint to the solver's tolerance


@pytest.fixture(scope='module')
def cfg(repo):
    return load_config(repo / 'config' / 'paper.yaml')


def outside(cfg, rows):
    """The ticks at which some tracking UAV's true state is outside (14c), (14d), d_c,saf or d_o,saf."""
    return set().union(*ticks_outside(cfg, rows, TOL).values())


def test_the_paper_configuration_flies_the_hard_problems_trajectories(cfg):
    # an exact penalty: where the hard problem is feasible, the soft one has its optimum (issue 16, item 1)
    assert cfg.constraints.mode == 'soft'
    runs = {}
    for mode in ('hard', 'soft'):
        rows = Simulator(replace(cfg, constraints=replace(cfg.constraints, mode=mode))).run().record
        runs[mode] = rows.sorted_trajectories()
    states = {m: np.array([[r.px, r.py, r.pz, r.vx, r.vy, r.vz] for r in rows]) for m, rows in runs.items()}
    assert np.abs(states['hard'] - states['soft']).max() <= 1e-6
    assert max(max(r.slack) for r in runs['soft']) < 1e-9           # no slack used
    assert {r.status for r in runs['soft'] if r.uav} == {'ok'} and not outside(cfg, runs['soft'])


# (name, --initial-state overrides, the last tick the swarm may still be outside a constraint). The
# input bounds (14e) allow no faster: at |u| <= 1.5 m/s^2 per axis a hover reaches V_min = 1 m/s in
# 2 ticks at the earliest, 0.4 m of height takes 3 ticks, 0.44 m away from an obstacle 3, 1 m/s
# of overspeed 2; the local problems also keep to the formation and to the other constraints.
BAD_STARTS = [
    ('hovering below the speed band', 'hover', 4),
    ('hovering 2.06 m from an obstacle (d_o,saf 2.5 m)', {3: [23.0, 10.5, 1.8, 0.0, 0.0, 0.0]}, 7),
    ('0.4 m above the height band', {5: [-2.0, 15.0, 2.9, 2.5, 0.0, 0.0]}, 4),
    ('0.5 m below the height band', {6: [-2.0, -15.0, 1.0, 2.5, 0.0, 0.0]}, 5),
    ('1 m/s over the speed band', {7: [-6.0, 20.0, 1.8, 5.0, 0.0, 0.0]}, 4),
    ('two UAVs 0.8 m apart (d_c,saf 1.2 m)', {1: [6.0, 5.0, 1.8, 2.5, 0.0, 0.0],
                                             3: [6.0, 5.8, 1.8, 2.5, 0.0, 0.0]}, 3),
]


@pytest.mark.parametrize('name, states, within', BAD_STARTS, ids=[b[0] for b in BAD_STARTS])
def test_a_bad_start_is_pushed_back_into_every_constraint_without_a_fallback(cfg, name, states, within):
    if states == 'hover':
        states = {i: [*cfg.uav(i).initial_state[:3], 0.0, 0.0, 0.0] for i in cfg.ids}
    run = cfg.with_overrides(initial_states=states, ticks=60)
    rows = Simulator(run).run().record.sorted_trajectories()
    bad = outside(run, rows)
    assert 0 in bad, 'the start is not outside a constraint'
    assert max(bad) <= within, sorted(bad)                          # back inside, and it stays inside
    assert {r.status for r in rows if r.uav} == {'ok'}               # never without an answer
    assert max(max(r.slack) for r in rows if r.tick == 0) > 0.1       # and it said so
    assert max(max(r.slack) for r in rows if r.tick > within) < 1e-6


def test_the_hard_problem_has_no_answer_from_such_a_start(cfg):
    # what mpc.constraints: hard (the paper's exact problem) does with the hover: fallbacks, never back
    states = {i: [*cfg.uav(i).initial_state[:3], 0.0, 0.0, 0.0] for i in cfg.ids}
    run = cfg.with_overrides(initial_states=states, ticks=10, constraints='hard')
    rows = Simulator(run).run().record.sorted_trajectories()
    assert all(r.status == 'fallback' for r in rows if r.uav)


def test_a_solve_stopped_at_its_time_budget_flies_nothing_worse_than_the_shifted_plan(cfg):
    from uav_dmpc.core.agent import TrackingAgent
    from uav_dmpc.core.leader import Leader
    from uav_dmpc.core.model import zero_input_prediction
    leader = Leader(cfg.leader_initial_state, cfg.dt, cfg.horizon).plan(0).states
    hover = cfg.with_overrides(initial_states={3: [2.0, 10.0, 1.8, 0.0, 0.0, 0.0]})

    def first_plan(budget):
        agent = TrackingAgent(hover, 3)
        assumed = {j: zero_input_prediction(hover.uav(j).initial_state, cfg.horizon, cfg.dt)
                   for j in agent.neighbour_ids}
        return agent.plan(0, leader, assumed, budget=budget)
    free, ample, none = first_plan(None), first_plan(10.0), first_plan(1e-9)
    # a budget it does not reach changes nothing
    assert ample.status == free.status == 'ok' and np.array_equal(ample.inputs, free.inputs)
    # stopped before its first step: its iterate is where it started, no better than the shifted plan
    # (zero inputs at tick 0), so that is flown, and the plan says why
    assert none.solver_status.startswith('time budget: stopped after') and 'no better' in none.solver_status
    assert none.status == 'fallback' and not none.inputs.any()


def test_under_a_time_budget_a_failed_sqp_solve_is_rescued_by_the_quasi_newton_sqp_first(repo):
    # engage.yaml, UAV 3 at tick 0 (hovering inside d_o,saf): the exact-Hessian SQP fails on the
    # indefinite soft speed floor. In the simulator (no budget) IPOPT rescues it; in real time the
    # L-BFGS SQP does, in a fraction of IPOPT's time (mpc.solver.budget_rescue)
    engage = load_config(repo / 'config' / 'scenarios' / 'engage.yaml')
    assert engage.solver.budget_rescue == 'sqp_lbfgs'

    def tick0(budget):
        sim = Simulator(engage)
        log = sim.record_solves()
        sim.run(ticks=0)
        args = next(a for i, a, _ in log if i == 3)
        return sim.agents[3].mpc.solve(*args[:6], budget)
    free, timed = tick0(None), tick0(10.0)
    assert free.ok and '; rescue ipopt: Solve_Succeeded' in free.status and 'budget rescue' not in free.status
    assert timed.ok and '; budget rescue sqp_lbfgs: Solve_Succeeded' in timed.status and 'ipopt' not in timed.status
    lim = engage.limits
    assert lim.input_min <= timed.inputs.min() and timed.inputs.max() <= lim.input_max
    # the same answer: the same slack, eq. (10) within 0.1 % (the two stop at different tolerances)
    assert np.allclose(timed.slack, free.slack, atol=1e-4) and abs(timed.cost - free.cost) <= 1e-3 * free.cost
