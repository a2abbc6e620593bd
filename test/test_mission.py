"""UAV 0's mission (core.mission): a path, a stop, a resume, under eq. (1) and the input bounds; no ROS."""
import numpy as np
import pytest

from uav_dmpc.core import formation
from uav_dmpc.core.config import load_config
from uav_dmpc.core.errors import ConfigError
from uav_dmpc.core.leader import Leader
from uav_dmpc.core.mission import Command, command_problem
from uav_dmpc.core.model import zero_input_prediction
from uav_dmpc.core.scene import turn_limit


@pytest.fixture(scope='module')
def cfg(repo):
    return load_config(repo / 'config' / 'scenarios' / 'mission.yaml')


def fly(cfg, leader, ticks):
    states, inputs = [], []
    for k in range(ticks + 1):
        plan = leader.plan(k)
        states.append(leader.state.copy())
        inputs.append(plan.inputs[0].copy())
        # the horizon is the law rolled out: its first step is where UAV 0 goes
        leader.advance()
        assert np.allclose(leader.state, plan.states[1])
    return np.array(states), np.array(inputs)


def test_without_a_command_uav_0_is_the_papers_leader_exactly(repo):
    cfg = load_config(repo / 'config' / 'paper.yaml')
    leader = Leader(cfg.leader_initial_state, cfg.dt, cfg.horizon, cfg.guidance(), cfg.commands)
    for k in range(50):
        plan = leader.plan(k)
        assert not plan.inputs.any()
        assert np.array_equal(plan.states, zero_input_prediction(leader.state, cfg.horizon, cfg.dt))
        leader.advance()
    assert np.allclose(leader.state, cfg.leader_initial_state + [30, 0, 0, 0, 0, 0], atol=1e-9)


def test_a_path_that_turns_90_degrees_is_flown_within_the_band_the_bounds_and_the_formations_turn(cfg):
    leader = cfg.leader()
    states, inputs = fly(cfg, leader, cfg.ticks)
    speed = np.linalg.norm(states[:, 3:], axis=1)
    assert speed.min() >= cfg.limits.speed_min - 1e-9 and speed.max() <= cfg.limits.speed_max + 1e-9
    assert inputs.min() >= cfg.limits.input_min - 1e-12 and inputs.max() <= cfg.limits.input_max + 1e-12
    for w in cfg.commands[0].waypoints:
        assert np.linalg.norm(states[:, :3] - w, axis=1).min() < 2.0, w
    assert abs(states[:, 2] - 2.0).max() < 1e-9                    # the height held
    assert states[300, 4] < -2.4 and abs(states[300, 3]) < 0.1     # heading south after the turn
    heading = np.unwrap(np.arctan2(states[:, 4], states[:, 3]))
    # no tighter than keeps every slot of the formation in force (V, line from 250, circle from 360) in the band
    rate = np.abs(np.diff(heading)) / cfg.dt
    for shape, ticks in (('v', slice(0, 250)), ('line', slice(250, 360)), ('circle', slice(360, None))):
        limit = turn_limit(formation.offsets(shape, 6, 4.0), cfg.cruise_speed, cfg.limits.speed)
        assert rate[ticks].max() <= min(limit, cfg.guidance().turn_rate) + 1e-9, shape
    assert [(c.tick, c.kind) for c in leader.applied] == [(5, 'path'), (40, 'obstacles'), (100, 'obstacles'),
                                                          (250, 'formation'), (360, 'formation')]


def test_stop_brakes_to_v_min_holding_heading_and_height_and_resume_takes_the_path_again(cfg):
    leader = Leader(cfg.leader_initial_state, cfg.dt, cfg.horizon, cfg.guidance(),
                    [cfg.commands[0], Command(45, 'stop'), Command(52, 'resume')])
    states, _ = fly(cfg, leader, 80)
    speed = np.linalg.norm(states[:, 3:], axis=1)
    heading = states[:, 3:5] / speed[:, None]
    assert abs(speed[44] - 2.5) < 1e-6 and abs(speed[50] - cfg.limits.speed_min) < 1e-6   # braked within 6 ticks
    assert np.allclose(heading[45:52], heading[45]) and abs(states[45:52, 2] - 2.0).max() < 1e-9
    assert abs(speed[60] - cfg.cruise_speed) < 1e-6                 # resumed at cruise speed, on its path
    assert [(c.tick, c.kind) for c in leader.applied] == [(5, 'path'), (45, 'stop'), (52, 'resume')]


def test_a_live_command_applies_from_its_tick_and_the_paper_leader_resumes_its_velocity(repo):
    cfg = load_config(repo / 'config' / 'paper.yaml')
    leader = Leader(cfg.leader_initial_state, cfg.dt, cfg.horizon, cfg.guidance())
    leader.plan(0)
    leader.advance()
    leader.command(Command(1, 'stop'))
    leader.command(Command(20, 'resume'))
    states, _ = fly(cfg, leader, 40)
    assert abs(np.linalg.norm(states[15, 3:]) - 1.0) < 1e-6 and np.allclose(states[40, 3:], [3, 0, 0])


@pytest.mark.parametrize('waypoints, words', [
    ([], 'at least one pose'), ([(1.0, 2.0, float('nan'))], 'not 3 finite numbers'),
    ([(10.0, 0.0, 9.0)], 'outside the height band')])
def test_a_bad_path_is_refused_in_one_line(waypoints, words):
    assert words in command_problem('path', waypoints, (1.5, 2.5))
    assert command_problem('stop', [], (1.5, 2.5)) is None
    assert 'path, stop, resume, formation, obstacles' in command_problem('go', [], (0, 1))


def test_scripted_commands_are_checked_with_the_file_and_key_and_travel_as_parameters(repo, tmp_path):
    from uav_dmpc.core.parameters import from_parameters, to_parameters
    cfg = load_config(repo / 'config' / 'scenarios' / 'mission.yaml')
    assert from_parameters(to_parameters(cfg), 'params').commands == cfg.commands
    bad = tmp_path / 'bad.yaml'
    bad.write_text(f'include: {repo}/config/scenarios/mission.yaml\ncommands: [{{tick: 3, path: [[1, 2, 7]]}}]\n')
    with pytest.raises(ConfigError, match=r'commands\[0\]: pose 0 of the path is at z = 7 m, outside'):
        load_config(bad)
    bad.write_text(f'include: {repo}/config/paper.yaml\nleader: {{cruise_speed: 5}}\n')
    with pytest.raises(ConfigError, match='leader.cruise_speed: must be within the speed band'):
        load_config(bad)
