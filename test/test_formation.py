"""Formations and graphs generated for any M (core.formation), through the configuration."""
import numpy as np
import pytest
from helpers.chains import fly, v_chain

from uav_dmpc.core import formation
from uav_dmpc.core.config import load_config
from uav_dmpc.core.errors import ConfigError
from uav_dmpc.core.parameters import config_from_text, config_text


def write(tmp_path, repo, text, name='c.yaml'):
    path = tmp_path / name
    path.write_text(f'include: {repo / "config" / "paper.yaml"}\n{text}\n')
    return path


def test_the_generated_v_of_ten_is_the_papers_table_1_and_graph(tmp_path, repo):
    paper = load_config(repo / 'config' / 'paper.yaml')
    cfg = load_config(write(tmp_path, repo, 'formation: {shape: v, count: 10, spacing: 5, initial_height: 1.8, '
                                            'initial_velocity: [2.5, 0, 0]}\ntopology: {generate: chain}'))
    for a, b in zip(paper.uavs, cfg.uavs, strict=True):
        assert a.id == b.id and np.array_equal(a.offset, b.offset) and np.array_equal(a.initial_state, b.initial_state)
    assert cfg.graph == paper.graph


def test_a_generated_run_is_written_out_explicitly_and_reads_back_the_same(tmp_path, repo):
    cfg = load_config(repo / 'config' / 'scenarios' / 'v25.yaml')
    text = config_text(cfg)              # what /swarm/config carries (the flat parameters)
    assert 'formation' not in text and 'generate' not in text
    back = config_from_text(text, 'back')
    assert back.graph == cfg.graph and len(back.uavs) == 25
    assert all(np.array_equal(a.offset, b.offset) for a, b in zip(cfg.uavs, back.uavs, strict=True))


@pytest.mark.parametrize('shape', formation.SHAPES)
def test_every_shape_keeps_its_uavs_apart_and_behind_or_around_the_leader(shape):
    offs = np.array(formation.offsets(shape, 30, 4.0))
    gaps = np.linalg.norm(offs[:, None] - offs[None], axis=2) + np.eye(30) * 1e9
    assert gaps.min() >= 4.0 - 1e-9                      # at least the spacing between any two
    assert np.linalg.norm(offs, axis=1).min() >= 4.0 - 1e-9   # and from the leader
    if shape != 'circle':
        assert (offs[:, 0] < 0).all()                   # behind it


def test_generated_graphs_are_connected_and_as_named(tmp_path, repo):
    for text in ('formation: {shape: line, count: 6, spacing: 4}\ntopology: {generate: ring}',
                 'formation: {shape: grid, count: 9, spacing: 4}\ntopology: {generate: k_nearest, k: 3}'):
        cfg = load_config(write(tmp_path, repo, text))
        assert not cfg.graph.unreachable_from_leader()
    ring = load_config(write(tmp_path, repo, 'formation: {shape: circle, count: 8, spacing: 4}\n'
                                             'topology: {generate: ring, leader_links: [1]}'))
    assert ring.graph.edges == tuple(sorted([(i, i + 1) for i in range(1, 8)] + [(1, 8)]))
    near = formation.edges('k_nearest', 'grid', formation.offsets('grid', 9, 4.0), k=2)
    degree = {i: sum(i in e for e in near) for i in range(1, 10)}
    assert min(degree.values()) >= 2


def test_generation_errors_name_the_key(tmp_path, repo):
    cases = (('formation: {shape: star, count: 5, spacing: 4}', 'formation.shape', 'must be one of v, line'),
             ('formation: {shape: v, count: 0, spacing: 4}', 'formation.count', '>= 1'),
             ('formation: {shape: v, count: 5, spacing: 4}\ntopology: {generate: k_nearest, k: 5}', 'topology.k',
              'k must be in 1..4'),
             ('topology: {generate: star}', 'topology.generate', 'must be one of chain, ring, k_nearest'),
             ('formation: {shape: v, count: 5, spacng: 4}', 'formation.spacng', "did you mean 'formation.spacing'"))
    for text, key, words in cases:
        with pytest.raises(ConfigError) as err:
            load_config(write(tmp_path, repo, text))
        assert key in str(err.value) and words in str(err.value), str(err.value)
    both = tmp_path / 'both.yaml'
    both.write_text((repo / 'config' / 'paper.yaml').read_text() + '\nformation: {shape: v, count: 4, spacing: 5}\n')
    with pytest.raises(ConfigError, match='give either formation'):
        load_config(both)


def test_the_papers_scheme_converges_on_a_16_uav_chain_and_chatters_on_25(repo, tmp_path):
    # issue 11: the published scheme (synchronous updates against assumed neighbour trajectories)
    # goes unstable on long chains; this pins the threshold the stabilised scheme must remove
    m16, jumps16, _, _ = fly(v_chain(repo, tmp_path, 16))
    assert m16.velocity_consistency > 0.999 and jumps16 < 0.05
    m25, jumps25, _, _ = fly(v_chain(repo, tmp_path, 25))
    assert jumps25 == pytest.approx(3.0)           # period-2 chatter between the +-1.5 m/s^2 limits
    assert m25.velocity_consistency < 0.6
