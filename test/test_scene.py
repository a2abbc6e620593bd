"""The formation and the obstacles in force (core.scene): changes, reassignment, moving obstacles; no ROS."""
import itertools
import math

import numpy as np
import pytest

from uav_dmpc.core import formation
from uav_dmpc.core.agent import TrackingAgent
from uav_dmpc.core.config import load_config
from uav_dmpc.core.errors import ConfigError
from uav_dmpc.core.mission import Command
from uav_dmpc.core.scene import (
    FormationChange,
    Obstacle,
    Scene,
    assignment,
    formation_problem,
    new_offsets,
    obstacles_problem,
    turn_limit,
)


def test_the_assignment_is_the_cheapest_of_all_permutations():
    rng = np.random.default_rng(3)
    for n in range(1, 7):
        for _ in range(20):
            cost = rng.random((n, n))
            best = min(sum(cost[i, p[i]] for i in range(n)) for p in itertools.permutations(range(n)))
            got = assignment(cost)
            assert sorted(got) == list(range(n)) and sum(cost[i, got[i]] for i in range(n)) == pytest.approx(best)


def test_reassign_gives_the_slots_out_by_least_travel_and_without_it_by_id():
    v = dict(enumerate(formation.offsets('v', 6, 4.0), start=1))
    line = formation.offsets('line', 6, 4.0)
    kept = new_offsets(v, FormationChange('line', 4.0))
    assert all(np.array_equal(kept[i], line[i - 1]) for i in v)
    # a V mirrored (its wings swapped) goes back to the V by least travel: every UAV keeps its side
    mirrored = {i: p * [1, -1, 1] for i, p in v.items()}
    back = new_offsets(mirrored, FormationChange('v', 4.0, reassign=True))
    assert all(np.allclose(back[i], mirrored[i]) for i in v)
    explicit = new_offsets(v, FormationChange(ids=(2, 1, 3, 4, 5, 6), offsets=tuple(
        tuple(float(x) for x in p) for p in line)))
    assert np.array_equal(explicit[2], line[0]) and np.array_equal(explicit[1], line[1])


@pytest.mark.parametrize('change, words', [
    (FormationChange('hexagon', 4.0), 'a formation shape is one of v, line, grid, circle'),
    (FormationChange('line', -1.0), 'spacing must be a positive number'),
    (FormationChange(ids=(1, 2), offsets=((0, 1, 0), (0, -1, 0))), "ids [1, 2] are not the run's UAVs [1, 2, 3]"),
    (FormationChange(ids=(1, 2, 3), offsets=((0, 1, 0),)), '3 ids but 1 offsets'),
    (FormationChange(ids=(1, 2, 3), offsets=((0, 1, 0), (0, math.nan, 0), (1, 1, 0))), 'UAV 2 is not 3 finite'),
])
def test_a_formation_that_cannot_be_flown_is_refused_in_one_line(change, words):
    assert words in formation_problem(change, (1, 2, 3))


@pytest.mark.parametrize('obstacles, words', [
    ((Obstacle(1, (0.0, 0.0), radius=-0.5),), 'negative radius'),
    ((Obstacle(1, (math.nan, 0.0)),), 'not finite numbers'),
    ((Obstacle(1, (0.0, 0.0), (math.inf, 0.0)),), 'not finite numbers'),
    ((Obstacle(1, (0.0, 0.0)), Obstacle(1, (5.0, 0.0))), 'id 1 is given twice'),
])
def test_an_obstacle_set_that_cannot_be_applied_is_refused_in_one_line(obstacles, words):
    assert words in obstacles_problem(obstacles)
    assert obstacles_problem(()) is None


def test_a_moving_obstacle_is_predicted_at_constant_velocity_from_the_tick_its_set_applied():
    scene = Scene({1: np.zeros(3)}, [Obstacle(1, (10.0, 0.0))], 0.2, commands=[
        Command(10, 'obstacles', obstacles=(Obstacle(7, (0.0, 5.0), (1.0, -0.5), 0.5),))])
    assert np.array_equal(scene.obstacle_positions(3, 2), [[[10, 0], [10, 0], [10, 0]]])
    assert [c.tick for c in scene.at(12)] == [10]
    got = scene.obstacle_positions(12, 5)[0]
    want = [[0.0 + 0.2 * n, 5.0 - 0.1 * n] for n in range(2, 8)]   # 2 ticks after its set applied, then Np on
    assert np.allclose(got, want) and np.array_equal(scene.radii, [0.5])
    positions, radii = scene.parked(12, 5, 3)   # a problem with 3 slots: 2 spare, out of every range
    assert np.allclose(positions[0], want) and (positions[1:] >= 1e5).all() and np.array_equal(radii, [0.5, 0, 0])


def test_offsets_turn_with_uav_0s_heading_and_straight_along_x_are_the_world_frames_exactly():
    offsets = {i: p for i, p in enumerate(formation.offsets('v', 4, 4.0), start=1)}
    heading, world = Scene(offsets, [], 0.2, 'heading'), Scene(offsets, [], 0.2, 'world')
    straight = np.array([[k * 0.6, 0, 2, 3.0, 0, 0] for k in range(6)])
    a, b = heading.slots(offsets, straight), world.slots(offsets, straight)
    assert all(np.array_equal(a[i][:, :3], b[i][:, :3]) and not a[i][:, 3:].any() for i in offsets)
    north = straight[:, [1, 0, 2, 4, 3, 5]]     # flying +y: the V points north
    turned = heading.slots(offsets, north)
    for i, p in offsets.items():
        assert np.allclose(turned[i][0, :3], [-p[1], p[0], p[2]])
    # turning at omega: a slot flies omega x p beside UAV 0
    omega, v = 0.1, 3.0
    psi = omega * 0.2 * np.arange(6)
    arc = np.column_stack([np.zeros((6, 3)), v * np.cos(psi), v * np.sin(psi), np.zeros(6)])
    slot = heading.slots(offsets, arc)[1][0]
    assert np.allclose(slot[3:5], omega * np.array([-slot[1], slot[0]]), rtol=0.02)


def test_the_slots_kept_from_tick_to_tick_and_of_now_alone_are_slots_own_and_follow_the_commands():
    # the slot and the neighbours' sum an agent plans with are kept while UAV 0's velocities stay: they
    # must be what slots() gives, to the bit, and change with a formation command, a turn and the frame
    offsets = {i: p for i, p in enumerate(formation.offsets('v', 4, 4.0), start=1)}
    turn = Command(5, 'formation', formation=FormationChange('line', 3.0))
    straight = np.array([[k * 0.6, 0, 2, 3.0, 0, 0] for k in range(6)])
    psi = 0.02 * np.arange(6)
    arc = np.column_stack([np.zeros((6, 3)), 3 * np.cos(psi), 3 * np.sin(psi), np.zeros(6)])
    for frame in ('heading', 'world'):
        scene = Scene(offsets, [], 0.2, frame, commands=[turn])
        for tick, leader in [(0, straight), (1, straight + [0.6, 0, 0, 0, 0, 0]), (2, arc), (5, arc), (6, straight)]:
            scene.at(tick)
            slot, total = scene.slot_and_neighbours(2, (1, 3), leader)
            every = scene.slots((2, 1, 3), leader)
            assert np.array_equal(slot, every[2]) and np.array_equal(total, np.sum([every[1], every[3]], axis=0))
            assert np.array_equal(scene.slots_now((2, 1, 3), leader), [every[i][0] for i in (2, 1, 3)])
        assert np.array_equal(scene.slot_and_neighbours(4, (), straight)[1], np.zeros((6, 6)))
        hover = np.zeros((6, 6))     # UAV 0 hovers: the heading it last flew holds
        for last in (straight, straight[:, [1, 0, 2, 4, 3, 5]]):
            scene.settle(last[0])
            assert np.array_equal(scene.slot_and_neighbours(2, (1, 3), hover)[0], scene.slots((2,), hover)[2])
        assert not np.array_equal(slot, Scene(offsets, [], 0.2, frame).slot_and_neighbours(2, (1, 3), straight)[0])


def test_the_turn_limit_puts_the_outermost_slot_at_the_edge_of_the_speed_band():
    offsets = formation.offsets('v', 6, 4.0)
    limit = turn_limit(offsets, 2.5, (1.0, 4.0))
    speeds = [math.hypot(2.5 - w * p[1], w * p[0]) for p in offsets for w in (limit, -limit)]
    assert max(speeds) == pytest.approx(4.0) and min(speeds) >= 1.0
    assert all(1.0 <= math.hypot(2.5 - w * p[1], w * p[0]) <= 4.0 + 1e-9
               for p in offsets for w in np.linspace(-limit, limit, 21))


def test_an_agent_builds_its_problem_again_for_more_obstacles_than_it_has_slots(repo):
    cfg = load_config(repo / 'config' / 'paper.yaml')
    agent = TrackingAgent(cfg, 3)
    assert agent.problem.n_obstacles == 2
    agent.scene.command(Command(0, 'obstacles', obstacles=tuple(Obstacle(h, (30.0 + 5 * h, 12.0), radius=0.3)
                                                                     for h in range(4))))
    leader = cfg.leader().plan(0).states
    obstacles, around = agent.surroundings(0, leader)
    assert agent.problem.n_obstacles == 4 and obstacles.shape == (4, cfg.horizon + 1, 2)
    assert np.array_equal(around.radii, [0.3] * 4)


def test_obstacles_and_formation_commands_are_checked_with_the_file_and_travel_as_parameters(repo, tmp_path):
    from uav_dmpc.core.parameters import from_parameters, to_parameters
    cfg = load_config(repo / 'config' / 'scenarios' / 'mission.yaml')
    again = from_parameters(to_parameters(cfg), 'params')
    assert again.commands == cfg.commands and again.obstacle_set == cfg.obstacle_set and again.frame == 'heading'
    bad = tmp_path / 'bad.yaml'
    for text, words in (
            ('obstacles: [{position: [1, 2], radius: -1}]', r'obstacles\[0\].radius: must be a number of m >= 0'),
            ('commands: [{tick: 3, command: formation, formation: {shape: line}}]',
             r'commands\[0\].formation: a formation spacing must be a positive number'),
            ('commands: [{tick: 3, command: obstacles, obstacles: [{position: [1, 2], speed: 3}]}]',
             r'commands\[0\].obstacles\[0\]: must be \{position'),
            ('formation: {frame: body}', r'formation.frame: must be one of heading, world')):
        bad.write_text(f'include: {repo}/config/paper.yaml\n{text}\n')
        with pytest.raises(ConfigError, match=words):
            load_config(bad)
