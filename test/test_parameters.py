"""The configuration survives the trip through flat (ROS) parameters unchanged."""
import numpy as np
import pytest

from uav_dmpc.core.config import load_config
from uav_dmpc.core.errors import ConfigError
from uav_dmpc.core.parameters import SCHEMA, from_parameters, to_parameters


@pytest.mark.parametrize('name', ['paper.yaml', 'scenarios/no_obstacles.yaml'])
def test_round_trip(repo, name):
    cfg = load_config(repo / 'config' / name)
    params = to_parameters(cfg)
    assert set(params) <= set(SCHEMA)
    back = from_parameters(params, 'params')
    assert to_parameters(back) == params
    assert back.uavs == cfg.uavs and back.graph == cfg.graph and back.solver == cfg.solver
    np.testing.assert_array_equal(back.obstacles, cfg.obstacles)
    for u in cfg.uavs:
        np.testing.assert_array_equal(back.uav(u.id).initial_state, u.initial_state)
        np.testing.assert_array_equal(back.uav(u.id).offset, u.offset)
    np.testing.assert_array_equal(back.terminal_weight, cfg.terminal_weight)


def test_empty_lists_travel_as_counts(repo):
    params = to_parameters(load_config(repo / 'config' / 'scenarios' / 'no_obstacles.yaml'))
    assert params['obstacle_count'] == 0 and 'obstacles' not in params


def test_bad_parameters_are_named(repo):
    params = to_parameters(load_config(repo / 'config' / 'paper.yaml'))
    with pytest.raises(ConfigError, match='uav_offsets'):
        from_parameters({**params, 'uav_offsets': params['uav_offsets'][:-1]}, '/uav3')
    with pytest.raises(ConfigError, match='obstacles: parameter is not set but obstacle_count = 2'):
        from_parameters({k: v for k, v in params.items() if k != 'obstacles'}, '/uav3')
    with pytest.raises(ConfigError, match='/uav3: limits.speed'):
        from_parameters({**params, 'speed_limits': [5.0, 1.0]}, '/uav3')
