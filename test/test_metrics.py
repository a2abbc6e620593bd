"""Eqs. (15)-(24) against hand-computed values, and their properties."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from uav_dmpc.core import metrics as M
from uav_dmpc.core.config import Communication, Safety
from uav_dmpc.core.graph import Graph
from uav_dmpc.core.scene import Obstacle, Scene

SAFETY = Safety(1.2, 2.5, 4.0)
COMM = Communication(10, -80, -20, 1e6)


class Cfg:
    def __init__(self, graph, offsets, obstacles=()):
        self.graph = graph
        self.uavs = [type('U', (), {'id': i, 'offset': np.array(o, dtype=float)}) for i, o in offsets.items()]
        self.ids = tuple(offsets)
        self.obstacles = np.array(obstacles, dtype=float).reshape(-1, 2)
        self.safety, self.communication = SAFETY, COMM

    def scene(self):
        return Scene({u.id: u.offset for u in self.uavs}, [Obstacle(h + 1, (x, y)) for h, (x, y) in
                                                            enumerate(self.obstacles)], 0.2, 'world')


def two_uavs():
    graph = Graph((1, 2), ((1, 2),), (1,))
    cfg = Cfg(graph, {1: [-8, 5, 0], 2: [-8, -5, 0]})
    leader = np.array([10, 0, 2, 3, 0, 0.0])
    states = {1: np.array([2, 5, 2, 3, 0, 0.0]), 2: np.array([3, -5, 2, 2, 0, 0.0])}
    return cfg, leader, states


def test_formation_error_by_hand():
    cfg, leader, states = two_uavs()
    z = M.formation_errors(leader, states, cfg.graph, {u.id: u.offset for u in cfg.uavs})
    np.testing.assert_allclose(z[1], [-1, 0, 0, 1, 0, 0])    # leader part 0, neighbour part (x1-x1r)-(x2-x2r)
    np.testing.assert_allclose(z[2], [1, 0, 0, -1, 0, 0])    # b_2 = 0


def test_all_metrics_by_hand():
    cfg, leader, states = two_uavs()
    v = M.SwarmEvaluator(cfg).evaluate(leader, states)
    assert v.velocity_consistency == pytest.approx(math.exp(-1))   # eqs. (15), (16)
    assert v.position_matching == pytest.approx(math.exp(-1))      # eqs. (17), (18)
    assert v.communication_equilibrium == pytest.approx(1.0)       # one neighbour each
    assert v.safety == 1.0 and v.min_obstacle_distance == math.inf
    assert v.velocity_alignment_baseline == pytest.approx(1.0)     # parallel velocities
    assert v.position_matching_baseline == pytest.approx(math.exp(-1))
    assert v.min_inter_uav_distance == pytest.approx(math.dist([10, 0, 2], [3, -5, 2]))   # the leader counts
    assert v.num_uavs == 2


def test_communication_equilibrium_by_hand():
    graph = Graph((1, 2, 3), ((1, 2), (1, 3)), (1,))
    pos = {1: np.zeros(3), 2: np.array([10.0, 0, 0]), 3: np.array([0, 5.0, 0])}
    c12, c13 = 1e6 * math.log2(1 + 1e7 / 100), 1e6 * math.log2(1 + 1e7 / 25)   # alpha = P rho / (sigma^2 d^2)
    expected = ((c12 + c13) / 2 / c13 + 1 + 1) / 3
    assert M.communication_equilibrium(pos, graph, COMM) == pytest.approx(expected)


def test_velocity_alignment_baseline_ignores_magnitude():
    graph = Graph((1, 2), ((1, 2),), (1,))
    assert M.velocity_alignment_baseline({1: [3, 0, 0], 2: [1, 0, 0]}, graph) == pytest.approx(1.0)
    assert M.velocity_alignment_baseline({1: [3, 0, 0], 2: [0, 1, 0]}, graph) == pytest.approx(0.0)


@pytest.mark.parametrize('d, score', [(2.0, 0.0), (2.5, 0.0), (3.0, 2 * 0.5 / 1.5), (3.25, 1.0),
                                      (3.2499, 2 * 0.7499 / 1.5), (10.0, 1.0)])
def test_safety_layers_eq_22(d, score):
    assert M.safety_score(d, SAFETY) == pytest.approx(score)


@given(st.floats(0, 20), st.floats(0, 20))
def test_safety_score_is_monotone_and_bounded(a, b):
    lo, hi = sorted((a, b))
    assert 0.0 <= M.safety_score(lo, SAFETY) <= M.safety_score(hi, SAFETY) <= 1.0


def test_e3_takes_the_worst_uav_and_obstacle():
    pos = {1: np.array([3.0, 0, 2]), 2: np.array([0, 10.0, 2])}
    assert M.swarm_safety(pos, np.array([[0.0, 0.0]]), SAFETY) == pytest.approx(2 * 0.5 / 1.5)
    assert M.swarm_safety(pos, np.zeros((0, 2)), SAFETY) == 1.0


coord = st.floats(-30, 30, allow_nan=False)
state = arrays(np.float64, 6, elements=coord)
shift = arrays(np.float64, 3, elements=st.floats(-100, 100))


@settings(max_examples=60, deadline=None)
@given(st.lists(state, min_size=3, max_size=3), state, shift)
def test_metrics_are_in_range_and_translation_invariant(xs, leader, c):
    graph = Graph((1, 2, 3), ((1, 2), (2, 3)), (1,))
    cfg = Cfg(graph, {1: [-8, 5, 0], 2: [-8, -5, 0], 3: [-12, 10, 0]}, obstacles=[[5, 5]])
    states = {i + 1: x for i, x in enumerate(xs)}
    base = M.SwarmEvaluator(cfg).evaluate(leader, states)
    moved_cfg = Cfg(graph, {1: [-8, 5, 0], 2: [-8, -5, 0], 3: [-12, 10, 0]}, obstacles=[[5 + c[0], 5 + c[1]]])
    move = np.concatenate([c, np.zeros(3)])
    moved = M.SwarmEvaluator(moved_cfg).evaluate(leader + move, {i: x + move for i, x in states.items()})
    for name in M.MetricsValue.FIELDS[:6]:
        value = getattr(base, name)
        lowest = -1.0 if name == 'velocity_alignment_baseline' else 0.0   # eq. (23) averages cosines
        assert lowest - 1e-12 <= value <= 1 + 1e-12, (name, value)
        assert getattr(moved, name) == pytest.approx(value, abs=1e-9)
    assert moved.min_inter_uav_distance == pytest.approx(base.min_inter_uav_distance, abs=1e-9)


def test_missing_uavs_are_left_out_not_invented():
    cfg, leader, states = two_uavs()
    v = M.SwarmEvaluator(cfg).evaluate(leader, {1: states[1]})
    assert v.num_uavs == 1
    assert v.velocity_consistency == pytest.approx(1.0)   # UAV 1 alone matches the leader exactly


@settings(max_examples=80, deadline=None)
@given(st.lists(st.one_of(state, st.just(np.zeros(6))), min_size=4, max_size=4), state)
def test_the_swarm_scored_in_one_call_is_the_array_functions_to_the_bit(xs, leader):
    # UAV 4 has no neighbour (eqs. (19), (23), (24) take 1), zero velocities (the cosine's cases), and
    # co-located UAVs (the SNR's floor) come up among the drawn states
    graph = Graph((1, 2, 3, 4), ((1, 2), (2, 3), (1, 3)), (1, 4))
    cfg = Cfg(graph, {1: [-8, 5, 0], 2: [-8, -5, 0], 3: [-12, 10, 0], 4: [-4, 0, 0]}, obstacles=[[5, 5], [0, -3]])
    states = {i + 1: x for i, x in enumerate(xs)}
    assert M.SwarmEvaluator(cfg)._kernels, 'the kernel was not built'
    arrays = M.SwarmEvaluator(cfg, kernel=False)
    assert M.SwarmEvaluator(cfg).evaluate(leader, states) == arrays.evaluate(leader, states)


@pytest.mark.parametrize('name', ['paper.yaml', 'scenarios/mission.yaml', 'scenarios/engage.yaml',
                                  'scenarios/scenario3.yaml'])
def test_a_flown_run_scored_in_one_call_is_the_array_functions_to_the_bit(repo, name):
    from uav_dmpc.core.config import load_config
    from uav_dmpc.core.simulator import Simulator
    cfg = load_config(repo / 'config' / name).with_overrides(ticks=60)
    result = Simulator(cfg).run()      # its metrics: the kernel's (the whole swarm flies every tick)
    arrays = M.SwarmEvaluator(cfg, kernel=False)
    for k, plans in result.plans.items():
        states = {i: p.state for i, p in plans.items() if i != 0}
        assert arrays.evaluate(plans[0].state, states, k, plans[0].states) == result.metrics[k], k
