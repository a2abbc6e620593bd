"""Issue 11: the stability tool, the relay scheme, agent groups, one run over two hosts."""
import os
import subprocess
import sys

import numpy as np
import pytest
from helpers.chains import fly, v_chain
from helpers.runs import assert_same_run, bringup, simulate

from uav_dmpc.core.checks import check_rows
from uav_dmpc.core.config import load_config
from uav_dmpc.core.simulator import Simulator
from uav_dmpc.core.stability import analyse


def stability_tool(repo, *args):
    return subprocess.run([sys.executable, '-m', 'uav_dmpc.stability', *map(str, args)], cwd=repo,
                          capture_output=True, text=True, timeout=120)


def test_the_stability_tool_agrees_with_the_simulator_on_both_sides_of_the_threshold(repo, tmp_path):
    # the linearised loop of the paper's scheme leaves the unit circle between 16 and 18 UAVs
    assert analyse(v_chain(repo, tmp_path, 16)).radius < 1 < analyse(v_chain(repo, tmp_path, 18)).radius
    stable, unstable = v_chain(repo, tmp_path, 16), v_chain(repo, tmp_path, 20)
    out = stability_tool(repo, stable.source)
    assert out.returncode == 0 and 'rho = 0.99' in out.stdout and '(stable' in out.stdout, out.stdout + out.stderr
    out = stability_tool(repo, unstable.source, '--strict')
    assert out.returncode == 1 and 'unstable' in out.stdout and 'period-2 chatter' in out.stdout, out.stdout
    m16, jumps16, _, _ = fly(stable)
    assert m16.velocity_consistency > 0.999 and jumps16 < 0.05          # it said stable: the errors decay
    m20, jumps20, _, _ = fly(unstable)
    assert jumps20 > 2.0 and m20.velocity_consistency < 0.9              # it said chatter: at the input limits


def test_the_relay_scheme_removes_the_25_uav_chatter_and_meets_the_targets(repo, tmp_path):
    cfg = v_chain(repo, tmp_path, 25, scheme='relay')
    verdict = analyse(cfg)
    assert verdict.stable and verdict.radius < 0.95
    final, jumps, settled, checks = fly(cfg)
    assert final.velocity_consistency >= 0.999 and final.position_matching >= 0.995   # issue 11's targets at 200 s
    assert jumps < 1e-3 and checks.ok() and checks.fallbacks == 0
    assert settled is not None and settled * cfg.dt < 20.0


@pytest.mark.parametrize('count,graph', [(50, 'chain'), (100, 'chain'), (100, 'k_nearest')])
def test_the_relay_scheme_converges_with_50_and_100_uavs(repo, tmp_path, count, graph):
    cfg = v_chain(repo, tmp_path, count, graph, 'relay', duration=40.0)
    assert analyse(cfg).stable
    assert not analyse(v_chain(repo, tmp_path, count, graph, 'paper', duration=40.0)).stable
    final, jumps, settled, checks = fly(cfg)
    assert final.position_matching >= 0.999 and final.velocity_consistency >= 0.999
    assert jumps < 1e-3 and checks.ok() and settled is not None and settled * cfg.dt <= 25.0


def test_the_relay_scheme_keeps_the_papers_scenario_1_safe(repo):
    paper = load_config(repo / 'config' / 'paper.yaml')
    relay = paper.with_overrides(scheme='relay')
    results = {}
    for name, cfg in (('paper', paper), ('relay', relay)):
        result = Simulator(cfg).run()
        checks = check_rows(cfg, result.record.trajectories)
        assert checks.ok() and checks.fallbacks == 0, (name, checks)
        assert min(m.safety for m in result.metrics.values()) == 1.0          # E3 = 1 throughout
        results[name] = result.metrics[cfg.ticks]
    # the relayed leader settles the formation the paper's 10 UAVs leave slightly off at 40 s
    assert results['relay'].position_matching > results['paper'].position_matching
    assert results['relay'].velocity_consistency >= results['paper'].velocity_consistency


@pytest.mark.parametrize('compose', [False, True])
def test_relay_and_agent_groups_at_max_rate_equal_the_simulator(repo, tmp_path, domain_factory, compose):
    # the leader estimate travels on the plans: had the messages lost it, the UAVs with b_i = 0 would
    # fly the no-estimate damping instead and the two runs would differ
    config = tmp_path / 'relay.yaml'
    config.write_text(f'include: {repo / "config" / "paper.yaml"}\nmpc: {{scheme: relay}}\n')
    simulate(repo, tmp_path / 'sim', 60, config=config)
    code, stdout, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--rate', 'max', '--ticks', '60',
                                   '--agents-per-process', '4', *(['--compose-nodes'] if compose else []),
                                   config=str(config))
    assert code == 0, stderr
    logs = sorted(p.name for p in (tmp_path / 'run' / 'logs').iterdir())
    if compose:   # 10 agents in 3 (4 + 4 + 2), the metrics, world and leader in one, the recorder
        assert '5 processes' in stdout
        assert logs == ['agents1-4.log', 'agents5-8.log', 'agents9-10.log', 'metrics-world-leader.log',
                        'recorder.log'], logs
    else:
        assert '7 processes' in stdout
        assert logs == ['agents1-4.log', 'agents5-8.log', 'agents9-10.log', 'leader.log', 'metrics.log',
                        'recorder.log', 'world.log'], logs
    assert_same_run(tmp_path / 'sim', tmp_path / 'run')


def test_only_and_groups_refuse_what_they_cannot_do_in_one_line(repo, tmp_path, domain_factory):
    cases = ((['--only', 'uav1-5'], '--only starts a part of a run: give every host the same --run-id'),
             (['--only', 'uav1-12', '--run-id', '7'], 'names UAVs this run does not have'),
             (['--only', 'uav1,planner', '--run-id', '7'], "'planner' is not a node of this run"),
             (['--only', 'uav1', '--run-id', 'x7'], '--run-id takes an integer'),
             (['--agents-per-process', '0'], '--agents-per-process must be >= 1'),
             (['--agents-per-process', '5', '--on-agent-exit', 'respawn'], 'it needs --agents-per-process 1'))
    for extra, words in cases:
        code, _, stderr = bringup(repo, tmp_path / 'run', domain_factory(), *extra)
        assert code == 2 and words in stderr and len(stderr.strip().splitlines()) == 1, stderr


def test_one_run_over_two_hosts_equals_the_single_host_run(repo, tmp_path, domain_factory, two_hosts):
    # 5 + 5 UAVs on two "hosts" (network namespaces: their own interfaces, only the veth between
    # them), discovering each other over UDP multicast on the subnet as two machines on a LAN do
    simulate(repo, tmp_path / 'sim', 60)
    domain = domain_factory()
    env = {**os.environ, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}
    common = [sys.executable, '-m', 'uav_dmpc.bringup', str(repo / 'config' / 'paper.yaml'), '--rate', 'max',
              '--ticks', '60', '--domain-id', str(domain), '--no-progress', '--run-id', '0x5eed']
    host_a, host_b = two_hosts
    a = subprocess.Popen(['ip', 'netns', 'exec', host_a, *common, '--out', str(tmp_path / 'a'),
                          '--only', 'uav1-5,leader,metrics,recorder,world'], cwd=repo, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    b = subprocess.Popen(['ip', 'netns', 'exec', host_b, *common, '--out', str(tmp_path / 'b'),
                          '--only', 'uav6-10'], cwd=repo, env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out_a, err_a = a.communicate(timeout=180)
        out_b, err_b = b.communicate(timeout=60)
    finally:
        for p in (a, b):
            if p.poll() is None:
                p.kill()
    assert a.returncode == 0, err_a
    assert b.returncode == 0, err_b
    assert_same_run(tmp_path / 'sim', tmp_path / 'a')
    # each host's run folder holds what it ran
    assert sorted(p.name for p in (tmp_path / 'a' / 'logs').iterdir()) == [
        'leader.log', 'metrics.log', 'recorder.log', 'uav1.log', 'uav2.log', 'uav3.log', 'uav4.log', 'uav5.log',
        'world.log']
    assert sorted(p.name for p in (tmp_path / 'b' / 'logs').iterdir()) == [f'uav{i}.log' for i in (10, 6, 7, 8, 9)]
    assert (tmp_path / 'a' / 'bag' / 'metadata.yaml').is_file() and not (tmp_path / 'b' / 'bag').exists()
    assert 'this host ran uav6, uav7, uav8, uav9, uav10' in out_b
    for host in ('a', 'b'):
        assert (tmp_path / host / 'config.yaml').is_file() and (tmp_path / host / 'params.yaml').is_file()


def test_the_relayed_leader_estimate_comes_from_the_plan_a_tick_is_solved_from():
    from uav_dmpc.core.neighbours import NeighbourBook
    from uav_dmpc.core.scheme import LeaderEstimate
    leader = np.array([0.0, 0.0, 2.0, 3.0, 0.0, 0.0])
    book = NeighbourBook({2: np.zeros(6)}, 0.2, 5)
    plan = np.zeros((6, 6))
    book.receive(2, 3, plan, LeaderEstimate(3, leader))
    book.receive(2, 4, plan, LeaderEstimate(4, leader + 1))    # a neighbour already a tick ahead
    assert book.leader_estimate(2, 4).tick == 3               # tick 4 is solved from the tick-3 plan
    assert book.leader_estimate(2, 5).tick == 4
    assert not book.leader_estimate(2, 3).known
    held = LeaderEstimate(3, leader)
    predicted = held.prediction(5, 5, 0.2)                    # flown on with u = 0 from tick 3 to 5, then 5 more
    assert predicted.shape == (6, 6)
    assert predicted[0, 0] == pytest.approx(2 * 0.2 * 3.0) and predicted[5, 0] == pytest.approx(7 * 0.2 * 3.0)
    assert LeaderEstimate().fresher(held) is held and held.fresher(LeaderEstimate(2, leader)) is held
    assert held.fresher(LeaderEstimate(4, leader)).tick == 4


def test_a_node_group_refuses_what_it_cannot_run_in_one_line(capsys):
    from uav_dmpc.ros import node_group
    for argv, words in ((['--ros-args'], 'node_group needs --nodes NAME,... before --ros-args'),
                        (['--nodes', 'leader,planner'], "--nodes takes distinct names among metrics, world, leader, "
                         "got 'leader,planner'"),
                        (['--nodes', 'world,world'], 'distinct names')):
        assert node_group.main(argv) == 2
        err = capsys.readouterr().err
        assert words in err and len(err.strip().splitlines()) == 1, err


def test_bringup_groups_the_nodes_node_group_runs(repo):
    from uav_dmpc.launch.plan import NODE_GROUP
    from uav_dmpc.ros.node_group import NODES
    assert NODE_GROUP == tuple(NODES)


def test_compose_nodes_groups_what_this_host_starts_of_the_metrics_world_and_leader(repo):
    import argparse

    from uav_dmpc.cli.bringup import build
    from uav_dmpc.launch.plan import plan_run

    def plan(*args):
        ap = argparse.ArgumentParser()
        build(ap)
        return plan_run(ap.parse_args([str(repo / 'config' / 'paper.yaml'), '--no-record', *args]))
    whole = plan('--compose-nodes', '--agents-per-process', '5')
    assert whole.node_group() == ('metrics', 'world', 'leader') and whole.process_count == 3
    assert plan('--agents-per-process', '5').process_count == 5 and not plan().node_group()
    part = plan('--compose-nodes', '--only', 'uav1-5,leader,metrics', '--run-id', '7')
    assert part.node_group() == ('metrics', 'leader') and part.process_count == 6      # 5 agents, the two
    alone = plan('--compose-nodes', '--only', 'uav1,leader', '--run-id', '7')
    assert alone.node_group() == () and alone.process_count == 2                     # one node: no group
