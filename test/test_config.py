"""Loading config/paper.yaml and the scenarios; every error names the file and the key."""
import textwrap

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uav_dmpc.core.config import load_config
from uav_dmpc.core.errors import ConfigError


def test_paper_config_holds_tables_1_and_2(repo):
    cfg = load_config(repo / 'config' / 'paper.yaml')
    assert cfg.dt == 0.2 and cfg.horizon == 5 and cfg.obstacle_weight == 100
    assert cfg.ticks == 200   # 40 s
    assert (cfg.limits.speed_min, cfg.limits.speed_max) == (1.0, 4.0)
    assert (cfg.limits.height_min, cfg.limits.height_max) == (1.5, 2.5)
    assert (cfg.limits.input_min, cfg.limits.input_max) == (-1.5, 1.5)
    assert (cfg.safety.inter_uav_distance, cfg.safety.obstacle_distance, cfg.safety.detection_range) == (1.2, 2.5, 4.0)
    assert cfg.communication.bandwidth_hz == 1e6
    assert cfg.communication.snr_at_1m == pytest.approx(1e7)   # 10 dBm * -20 dB / -80 dBm
    assert len(cfg.uavs) == 10
    np.testing.assert_array_equal(cfg.uav(10).initial_state, [-10, -25, 1.8, 2.5, 0, 0])
    np.testing.assert_array_equal(cfg.uav(10).offset, [-24, -25, 0])
    np.testing.assert_array_equal(cfg.obstacles, [[25, 11], [55, -6]])
    np.testing.assert_array_equal(cfg.terminal_weight, np.eye(6))
    assert cfg.graph.leader_links == (1, 2)
    assert cfg.graph.neighbours(1) == (2, 3) and cfg.graph.neighbours(10) == (8,)
    assert [cfg.graph.in_degree(i) for i in cfg.ids] == [2, 2, 2, 2, 2, 2, 2, 2, 1, 1]   # N_i
    assert [cfg.graph.b(i) for i in cfg.ids] == [1.0, 1.0] + [0.0] * 8
    a = cfg.graph.adjacency()
    assert (a == a.T).all() and a.sum() == 18


@pytest.mark.parametrize('name, obstacles', [
    ('no_obstacles', []), ('scenario1', [[25, 11], [55, -6]]), ('scenario2', [[20, -7], [50, 11]]),
    ('scenario3', [[25, -13], [55, 23]]), ('scenario4', [[20, -23], [50, 17]])])
def test_scenarios_override_only_the_obstacles(repo, name, obstacles):
    base = load_config(repo / 'config' / 'paper.yaml')
    cfg = load_config(repo / 'config' / 'scenarios' / f'{name}.yaml')
    np.testing.assert_array_equal(cfg.obstacles, np.array(obstacles, dtype=float).reshape(-1, 2))
    assert cfg.obstacle_weight == base.obstacle_weight and cfg.uavs == base.uavs


@pytest.mark.parametrize('case, weight', [('lambda42', 42), ('lambda43', 43), ('lambda100', 100)])
def test_table_4_lambda_cases(repo, case, weight):
    assert load_config(repo / 'config' / 'scenarios' / f'{case}.yaml').obstacle_weight == weight


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


@pytest.mark.parametrize('override, key, words', [
    ('dynamics: {dt: -0.2}', 'dynamics.dt', 'must be > 0'),
    ('limits: {speed: [4, 1]}', 'limits.speed', 'min <= max'),
    ('mpc: {horizon: 2.5}', 'mpc.horizon', 'whole number'),
    ('mpc: {solver: {backend: cplex}}', 'mpc.solver.backend', 'must be one of'),
    ('mpc: {terminal_weight: [1, 1, 1, 1, 1, -1]}', 'mpc.terminal_weight', 'positive definite'),
    ('topology: {leader_links: [1, 2], edges: [[1, 1]]}', 'topology.edges[0]', 'self loop'),
    ('topology: {leader_links: [1], edges: [[1, 2]]}', 'topology', 'no path'),
    ('topology: {leader_links: [11], edges: []}', 'topology.leader_links', 'not a tracking UAV'),
    ('obstacles: [[1, 2, 3]]', 'obstacles[0]', 'list of 2'),
    ('safety: {detection_range: 2.0}', 'safety.detection_range', 'must exceed'),
    ('colour: red', 'colour', 'unknown key'),
    ('run: {duration: 40.1}', 'run.duration', 'whole number of sampling periods'),
    # a typo at any depth names the closest known key
    ('mpc: {horizn: 7}', 'mpc.horizn', "did you mean 'mpc.horizon'?"),
    ('mpc: {solver: {backnd: sqp}}', 'mpc.solver.backnd', "did you mean 'mpc.solver.backend'?"),
    ('safety: {obstacle_distanse: 2.5}', 'safety.obstacle_distanse', "did you mean 'safety.obstacle_distance'?"),
    ('run: {tiks: 10}', 'run.tiks', "did you mean 'run.ticks'?"),
])
def test_errors_name_file_and_key(repo, tmp_path, override, key, words):
    path = write(tmp_path, 'bad.yaml', f'include: {repo}/config/paper.yaml\n{override}\n')
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert err.value.key == key
    assert err.value.source == str(path.resolve())
    assert words in str(err.value) and str(path.resolve()) in str(err.value)


def test_error_in_included_file_names_that_file(tmp_path):
    base = write(tmp_path, 'base.yaml', 'dynamics: {dt: zero}\n')
    top = write(tmp_path, 'top.yaml', 'include: base.yaml\n')
    with pytest.raises(ConfigError) as err:
        load_config(top)
    assert err.value.source == str(base.resolve()) and err.value.key == 'dynamics.dt'


def test_missing_file_and_bad_yaml_and_cycles(tmp_path):
    with pytest.raises(ConfigError, match='cannot read'):
        load_config(tmp_path / 'nope.yaml')
    with pytest.raises(ConfigError, match='not valid YAML'):
        load_config(write(tmp_path, 'broken.yaml', 'a: [1, 2\n'))
    write(tmp_path, 'a.yaml', 'include: b.yaml\n')
    write(tmp_path, 'b.yaml', 'include: a.yaml\n')
    with pytest.raises(ConfigError, match='include cycle'):
        load_config(tmp_path / 'a.yaml')


def test_overrides_validate(repo):
    cfg = load_config(repo / 'config' / 'paper.yaml')
    assert cfg.with_overrides(obstacle_weight=43, ticks=10).obstacle_weight == 43
    with pytest.raises(ConfigError, match='--lambda'):
        cfg.with_overrides(obstacle_weight=float('nan'))


@pytest.mark.parametrize('override, key, words', [
    ('mpc: {horizon: 100000}', 'mpc.horizon', 'GiB of memory'),     # numpy would ask for 1.3 TiB
    ('mpc: {horizon: 300}', 'mpc.horizon', 'h of solver time'),
    ('run: {duration: 400000}', 'run', 'GiB of memory'),
])
def test_a_run_too_large_for_the_machine_is_refused_before_it_allocates(repo, tmp_path, override, key, words):
    import time
    path = write(tmp_path, 'huge.yaml', f'include: {repo}/config/paper.yaml\n{override}\n')
    start = time.monotonic()
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert time.monotonic() - start < 5
    assert err.value.key == key and words in str(err.value) and 'the limit is' in str(err.value)
    assert err.value.source == str(path.resolve())


def test_too_many_ticks_on_the_command_line_are_refused(repo):
    cfg = load_config(repo / 'config' / 'paper.yaml')
    with pytest.raises(ConfigError, match='GiB of memory'):
        cfg.with_overrides(ticks=10 ** 8)


@settings(max_examples=150, deadline=None)
@given(st.binary(max_size=300))
def test_any_bytes_as_a_config_file_are_a_config_error(tmp_path_factory, data):
    path = tmp_path_factory.mktemp('bytes') / 'any.yaml'
    path.write_bytes(data)
    try:
        load_config(path)
    except ConfigError as exc:
        assert str(path.resolve()) in str(exc)


def test_the_docs_key_table_is_the_declarations_table(repo):
    from uav_dmpc.core.config import key_table
    text = (repo / 'docs' / 'configuration.md').read_text()
    table = text.split('<!-- keys:begin -->\n', 1)[1].split('<!-- keys:end -->', 1)[0]
    assert table == key_table(), 'docs/configuration.md: re-run python -m uav_dmpc.sim --list-keys into it'


def test_every_declared_key_is_read_checked_and_a_parameter(repo, tmp_path):
    """The declarations alone give each key its reading, its range check and its ROS parameter."""
    from uav_dmpc.core.config import KEYS
    from uav_dmpc.core.parameters import SCHEMA, to_parameters
    cfg = load_config(repo / 'config' / 'paper.yaml')
    params = to_parameters(cfg)
    names = [k.name for k in KEYS.values()]
    assert len(names) == len(set(names)) and set(names) <= set(params) <= set(SCHEMA)
    checked = 0
    for k in KEYS.values():
        if k.kind not in ('float', 'int') or k.low is None:
            continue
        bad = k.low if k.low_open else k.low - 1
        *parents, leaf = k.path.split('.')
        override: object = {leaf: bad}
        for part in reversed(parents):
            override = {part: override}
        path = tmp_path / f'{k.path}.yaml'
        path.write_text(f'include: {repo}/config/paper.yaml\n' + __import__('yaml').safe_dump(override))
        with pytest.raises(ConfigError) as err:
            load_config(path)
        assert err.value.key == k.path and 'must be >' in str(err.value), k.path
        checked += 1
    assert checked >= 25


def test_a_key_added_later_means_its_declared_value_in_an_older_recording(repo):
    """Recorded parameters without a later key mean what its declaration says.

    mpc.solver.rescue_start came after runs were recorded: their parameters lack it and mean 0.5;
    mpc.constraints came later too, and its recorded meaning is the hard problem they flew.
    """
    from uav_dmpc.core.parameters import from_parameters, to_parameters
    params = to_parameters(load_config(repo / 'config' / 'paper.yaml'))
    old = {k: v for k, v in params.items() if k not in ('solver_rescue_start', 'constraints')}
    cfg = from_parameters(old, 'an old bag')
    assert cfg.solver.rescue_start == 0.5 and cfg.constraints.mode == 'hard'
    with pytest.raises(ConfigError, match='deadline: parameter is not set'):
        from_parameters({k: v for k, v in params.items() if k != 'deadline'}, 'an old bag')
