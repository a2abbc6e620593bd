"""The swarm as separate OS processes over ROS 2.

Equal to the simulator, robust to delays, crashes and signals, isolated by domain id.
"""
import csv
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers.procs import read_line, reap, start_helper
from helpers.runs import (
    assert_bag_opens,
    assert_same_run,
    assert_same_start,
    bringup,
    live_children,
    pid_of,
    simulate,
    stop,
    wait_for_tick0,
)

from uav_dmpc.storage.records import read_csv


@pytest.fixture(scope='module')
def sim60(repo, tmp_path_factory):
    out = tmp_path_factory.mktemp('sim60')
    simulate(repo, out, 60)
    return out


def test_rate_max_run_equals_the_simulator(repo, tmp_path, sim60, domain_factory):
    code, stdout, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--rate', 'max', '--ticks', '60')
    assert code == 0, stderr
    assert 'distributed run' in stdout and 'start-up (processes + discovery)' in stdout
    assert_same_run(sim60, tmp_path / 'run')
    # what the nodes counted and where the time went, typed in the run folder (issue 18 item 3)
    from uav_dmpc.storage.records import read_node_counts, read_timing
    nodes, drops = read_node_counts(tmp_path / 'run')
    assert {f'uav{i}' for i in range(1, 11)} | {'leader', 'metrics', 'world', 'recorder'} <= set(nodes) and not drops
    assert all(n.fallbacks == n.late_plans == n.stale_ticks == n.lost == 0 for n in nodes.values())
    timing = read_timing(tmp_path / 'run')
    assert timing.processes == 14 and timing.startup_s > 0 and 0 < timing.span_s < timing.ticking_s


def test_nodes_forked_from_one_server_fly_the_same_run(repo, tmp_path, sim60, domain_factory):
    """--start-method fork: the nodes forked from one process that imported once; the same run, to 0 m."""
    code, _, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--rate', 'max', '--ticks', '60',
                              '--agents-per-process', '5', '--start-method', 'fork')
    assert code == 0, stderr
    assert 'warning' not in stderr       # forked, not the fallback
    assert_same_run(sim60, tmp_path / 'run')


def test_a_fork_server_killed_mid_run_is_said_and_the_run_stopped(repo, tmp_path, domain_factory):
    tag = str(tmp_path / 'run')
    proc = bringup(repo, tmp_path / 'run', domain_factory(), '--ticks', '200', '--agents-per-process', '5',
                   '--start-method', 'fork', wait=False)
    wait_for_tick0(tag, proc)
    children = subprocess.run(['pgrep', '-P', str(proc.pid), '-f', 'uav_dmpc.launch.forkserver'],
                              capture_output=True, text=True, timeout=10).stdout.split()
    assert len(children) == 1
    nodes = [p for p in live_children(tag) if p != proc.pid]
    assert len(nodes) == 6                       # leader, world, metrics, recorder, two agent groups
    os.kill(int(children[0]), signal.SIGKILL)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 1
    assert re.search(r'the fork server \(pid \d+\) ended with exit code -9 while the run flew: its nodes stop '
                     r'with it', stderr), stderr
    # they stopped (SIGTERM from the kernel as their parent died), orphans now: at most zombies until reaped
    assert not [p for p in nodes if os.path.exists(f'/proc/{p}') and Path(f'/proc/{p}/stat').read_text().split()[2]
                != 'Z']


def test_the_composed_nodes_killed_mid_run_are_said_and_the_run_stopped(repo, tmp_path, domain_factory):
    """--compose-nodes: the metrics, world and leader share one process, and so its fate; the bag keeps the run."""
    tag = str(tmp_path / 'run')
    proc = bringup(repo, tmp_path / 'run', domain_factory(), '--ticks', '200', '--agents-per-process', '5',
                   '--compose-nodes', wait=False)
    wait_for_tick0(tag, proc, log='metrics-world-leader.log')
    group = [p for p in live_children(tag) if '--nodes' in Path(f'/proc/{p}/cmdline').read_text().split('\0')]
    assert len(group) == 1 and len(live_children(tag)) == 5   # bringup, the recorder, two agent groups, the nodes
    time.sleep(1.0)                                              # some ticks flown
    os.kill(group[0], signal.SIGKILL)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 1
    assert re.search(r'metrics-world-leader \(pid \d+\) died with exit code -9; log \S+metrics-world-leader\.log',
                     stderr), stderr
    assert 'Traceback' not in stderr and not live_children(tag)
    assert_bag_opens(tmp_path / 'run-bag', min_ticks=3)


def test_delayed_agent_does_not_make_others_use_stale_plans(repo, tmp_path, sim60, domain_factory):
    # UAV 3 takes 60 ms longer per solve: with the tick barrier the others wait, the result is unchanged
    code, _, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--rate', 'max', '--ticks', '60',
                              '--inject-delay', '3:0.06')
    assert code == 0, stderr
    assert_same_run(sim60, tmp_path / 'run')


def test_two_runs_on_one_domain_are_refused_or_run_side_by_side_in_namespaces(repo, tmp_path, sim60,
                                                                               domain_factory):
    domain = domain_factory()
    # a flies beside b's refusal and all of c, by construction: it is slowed to 0.4 s a tick for up to
    # 150 ticks (60 s) and stopped once c is done. With a 60-tick run slowed to 0.2 s, a slow day's a ended during
    # c's start-up (seen every time on 2026-12-17), and in clean clones one of c's nodes then never matched
    # its peers; a run starting while another leaves the domain is not what this tests
    a = bringup(repo, tmp_path / 'a', domain, '--rate', 'max', '--ticks', '150', '--inject-delay', '3:0.4',
                wait=False)
    try:
        wait_for_tick0(tmp_path / 'a', a, poll=0.05)
        code, _, stderr = bringup(repo, tmp_path / 'b', domain, '--rate', 'max', '--ticks', '60')
        assert code == 2 and stderr.strip().splitlines()[-1] == (
            f'python -m uav_dmpc.bringup: error: another uav_dmpc run is live on ROS_DOMAIN_ID={domain} in '
            'namespace /; start this one with --namespace NAME or --domain-id N')
        code, stdout, stderr = bringup(repo, tmp_path / 'c', domain, '--rate', 'max', '--ticks', '60',
                                       '--namespace', 'second')
        assert code == 0, stderr
        assert a.poll() is None, 'a ended before c did: it did not fly beside all of c'
        a.send_signal(signal.SIGINT)
        _, stderr = a.communicate(timeout=60)
    finally:
        stop(a)
    assert a.returncode == 130, stderr
    simulate(repo, tmp_path / 'sim150', 150)
    assert_same_start(tmp_path / 'sim150', tmp_path / 'a', least=10)   # each with exactly its solo result
    assert_same_run(sim60, tmp_path / 'c')
    from uav_dmpc.storage.bag import read_bag
    topics = {t for t, _, _, _ in read_bag(tmp_path / 'c-bag')}
    assert '/second/uav3/predicted_trajectory' in topics and '/second/swarm/config' in topics
    assert not [t for t in topics if not t.startswith('/second/')]


def test_two_bringups_started_at_once_on_one_domain_one_flies_the_other_refuses(repo, tmp_path, sim60,
                                                                                 domain_factory):
    # issue 18 item 4: neither sees a live run in its 0.5 s look; each says it is starting (its claim
    # on /swarm/status, stamped), and the later of the two refuses in one line instead of both stalling
    domain = domain_factory()
    runs = [bringup(repo, tmp_path / name, domain, '--rate', 'max', '--ticks', '60', wait=False) for name in 'ab']
    results = []
    for run in runs:
        stdout, stderr = run.communicate(timeout=300)
        results.append((run.returncode, stderr))
    assert sorted(code for code, _ in results) == [0, 2], results
    flew = 'ab'[[code for code, _ in results].index(0)]
    refused = next(stderr for code, stderr in results if code == 2)
    assert refused.strip().splitlines()[-1].endswith('start this one with --namespace NAME or --domain-id N')
    assert 'Traceback' not in refused
    assert_same_run(sim60, tmp_path / flew)


def test_two_runs_on_different_domains_do_not_see_each_other(repo, tmp_path, sim60, domain_factory):
    a = bringup(repo, tmp_path / 'a', domain_factory(), '--rate', 'max', '--ticks', '60', wait=False)
    b = bringup(repo, tmp_path / 'b', domain_factory(), '--rate', 'max', '--ticks', '60', wait=False)
    for p in (a, b):
        _, stderr = p.communicate(timeout=600)
        assert p.returncode == 0, stderr
    assert_same_run(sim60, tmp_path / 'a')
    assert_same_run(sim60, tmp_path / 'b')


def test_with_use_sim_time_a_real_time_run_follows_the_published_clock(repo, tmp_path, domain_factory):
    # issue 18 item 1: the nodes take time from their clock, so a simulated clock (/clock, here half
    # wall time from t = 1000 s) sets the ticks' pace, their stamps, the deadlines and the catch-up rule.
    # Half, not twice: at 2x a slow day's clean clone (cold import 1.7-2.9 s) had every agent behind the
    # clock from tick 0 and ticks with nothing to score; a simulator slower than real time is common too
    domain = domain_factory()
    clock = start_helper([sys.executable, str(Path(__file__).resolve().parent / 'helpers' / 'clock.py'), '1000',
                          '0.5'], 'PUBLISHING', dict(os.environ, ROS_DOMAIN_ID=str(domain)))
    try:
        code, _, stderr = bringup(repo, tmp_path / 'run', domain, '--ticks', '40', '--use-sim-time')
    finally:
        reap(clock)
    assert code == 0, stderr
    from uav_dmpc.storage.bag import deserialize, read_bag
    from uav_dmpc.storage.records import read_node_counts
    plans = read_bag(tmp_path / 'run-bag', {'/uav0/predicted_trajectory'})
    leader = [(t, deserialize(raw, m)) for _, m, t, raw in plans]
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in leader]
    assert len(leader) == 41 and 1000 < stamps[0] < 1000 + 0.5 * 120    # ROS time, not the wall clock (~1.8e9 s)
    assert stamps[-1] - stamps[0] == pytest.approx(40 * 0.2, abs=1e-6)
    wall = (leader[-1][0] - leader[0][0]) * 1e-9                       # when the recorder received them
    assert wall / 8.0 > 1.4, wall                                      # 8 s of ROS time in about 16 s of wall time
    nodes, _ = read_node_counts(tmp_path / 'run')
    assert len(read_csv(tmp_path / 'run' / 'metrics.csv')) == 41 and nodes['recorder'].dropped == 0


def test_late_plan_is_extrapolated_and_flagged_in_real_time(repo, tmp_path, domain_factory):
    # UAV 3 needs 350 ms per solve: its tick k-1 plan misses the 0.5 dt deadline of tick k at its
    # neighbours 1 and 5, who extrapolate it with eq. (8) and say so; the run still completes
    code, _, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--ticks', '8',
                              '--inject-delay', '3:0.35')
    assert code == 0, stderr
    logs = tmp_path / 'run' / 'logs'
    for uav in (1, 5):
        text = (logs / f'uav{uav}.log').read_text()
        assert 'plans of [3] late, extrapolated with eq. (8)' in text
    assert '[3]' not in (logs / 'uav9.log').read_text()     # not a neighbour of 3: never waits for it
    # 350 ms a solve is slower than dt: UAV 3 flies the ticks it falls behind on on its previous plan
    assert re.search(r'(ticks behind the clock|the world has flown its vehicle to tick \d+): flew tick',
                     (logs / 'uav3.log').read_text())
    # and flagged in the published messages (read back from the run's bag)
    from uav_dmpc.storage.bag import deserialize, read_bag
    flags = {}
    for _, msgtype, _, raw in read_bag(tmp_path / "run-bag", {'/uav1/predicted_trajectory',
                                                                 '/uav9/predicted_trajectory'}):
        m = deserialize(raw, msgtype)
        flags.setdefault(m.uav_id, []).append((list(m.late_neighbours), int(m.late_count)))
    assert sum(3 in late for late, _ in flags[1]) >= 6 and flags[1][-1][1] >= 6    # ticks 1..8: every one late
    # and it does not cascade: 1 and 5 solve at the deadline, still in time for their own neighbours.
    # A loaded machine may make any plan late now and then (CI did: one of UAV 9's, from UAV 7).
    assert sum(bool(late) for late, _ in flags[9]) <= 2, flags[9]
    # nothing lost: every UAV has a row for every tick, late ones included
    rows = read_csv(tmp_path / 'run' / 'trajectories.csv')
    assert {(r['tick'], r['uav']) for r in rows} == {(k, u) for k in range(9) for u in range(11)}


@pytest.mark.parametrize('sig, code', [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_stops_every_process_within_5_s(repo, tmp_path, domain_factory, sig, code):
    shm_before = set(os.listdir('/dev/shm'))
    tag = str(tmp_path / 'run')
    proc = bringup(repo, tmp_path / 'run', domain_factory(), '--ticks', '200', wait=False)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        log = Path(tag) / 'logs' / 'leader.log'
        if log.exists() and 'tick 0' in log.read_text():
            break
        time.sleep(0.2)
    else:
        proc.kill()
        pytest.fail('the run did not start')
    time.sleep(1.0)
    pids = live_children(tag)    # this run's children: their --params-file lies under tmp_path
    assert pids
    start = time.monotonic()
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=10)
    assert time.monotonic() - start < 5.0
    assert proc.returncode == code, stderr
    assert not any(os.path.exists(f'/proc/{p}') for p in pids)
    leaked = {f for f in set(os.listdir('/dev/shm')) - shm_before if f.startswith(('fastrtps', 'sem.fastrtps'))}
    assert not leaked
    # nothing lost: the ticks scored before the signal are on disk, and the bag is closed and valid
    assert len(read_csv(tmp_path / 'run' / 'metrics.csv')) >= 3
    assert_bag_opens(tmp_path / 'run-bag', min_ticks=3)


def test_with_stop_a_crashed_agent_is_reported_and_the_rest_stopped(repo, tmp_path, domain_factory):
    code, _, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--rate', 'max', '--ticks', '60',
                              '--inject-crash', '4:5', '--on-agent-exit', 'stop')
    assert code == 1
    assert 'uav4' in stderr and 'died with exit code 3' in stderr and 'crashing at tick 5' in stderr
    assert 'Traceback' not in stderr
    assert not live_children(str(tmp_path))
    assert_bag_opens(tmp_path / 'run-bag', min_ticks=5)


def test_bad_config_is_one_clear_line(repo, tmp_path, domain_factory):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(f'include: {repo}/config/paper.yaml\nlimits: {{input: [1, 2]}}\n')
    code, _, stderr = bringup(repo, tmp_path / 'run', domain_factory(), config=str(bad))
    assert code == 2 and 'limits.input: must contain 0' in stderr and 'Traceback' not in stderr


def test_topic_echo_once_during_a_run(repo, tmp_path, domain_factory):
    # both echoes are started before the run: each waits for the metrics node's publisher, so on a slow
    # day neither can come after the run's last tick (one started after the first echo once did)
    domain = domain_factory()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    cmd = [sys.executable, '-m', 'uav_dmpc.topic', 'echo', '/swarm/metrics', '--once', '--timeout', '120']
    echoes = [subprocess.Popen(c, cwd=repo, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
              for c in (cmd, [*cmd, '--field', 'num_uavs_expected'])]
    try:
        run = bringup(repo, tmp_path / 'run', domain, '--ticks', '40', wait=False)
        try:
            (whole, whole_err), (field, _) = (e.communicate(timeout=180) for e in echoes)
        finally:
            _, stderr = run.communicate(timeout=120)
    finally:
        for e in echoes:
            reap(e)
    assert run.returncode == 0, stderr
    assert echoes[0].returncode == 0, whole_err
    assert whole.count('---') == 1
    assert 'velocity_consistency: ' in whole and 'frame_id: world' in whole
    # the message echoed is the run's own: its E1,1 is metrics.csv's at its tick
    tick = int(re.search(r'^tick: (\d+)$', whole, re.M).group(1))
    echoed = float(re.search(r'^velocity_consistency: (\S+)$', whole, re.M).group(1))
    row = next(r for r in csv.DictReader((tmp_path / 'run' / 'metrics.csv').open()) if int(r['tick']) == tick)
    assert echoed == pytest.approx(float(row['velocity_consistency']), abs=1e-9)
    assert field.strip().splitlines()[0] == '10'


def test_node_parameters_come_from_the_run_params_file(repo, tmp_path, domain_factory):
    code, _, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--rate', 'max', '--ticks', '3',
                              '--lambda', '43')
    assert code == 0, stderr
    params = (tmp_path / 'run' / 'params.yaml').read_text()
    assert 'obstacle_weight: 43.0' in params and 'uav_offsets: [-8.0, 5.0, 0.0, -8.0, -5.0, 0.0' in params
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_factory()))
    bad = subprocess.run([sys.executable, '-m', 'uav_dmpc.ros.agent_node', '--ros-args', '--params-file',
                          str(tmp_path / 'run' / 'params.yaml'), '-p', 'uav_id:=12'],
                         env=env, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and 'uav_id: 12 is not a tracking UAV' in bad.stderr and 'Traceback' not in bad.stderr
    bare = subprocess.run([sys.executable, '-m', 'uav_dmpc.ros.agent_node', '--ros-args', '-p', 'uav_id:=1'],
                          env=env, capture_output=True, text=True, timeout=60)
    assert bare.returncode == 2 and 'dt: parameter is not set' in bare.stderr


def test_start_up_that_does_not_complete_is_reported_not_waited_on(repo, tmp_path, domain_factory):
    # 0.5 s is shorter than 14 processes take to start and discover each other (~4 s)
    start = time.monotonic()
    code, _, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--startup-timeout', '0.5')
    assert code == 1 and time.monotonic() - start < 30
    assert 'tick 0 did not start within 0.5 s; not READY' in stderr and 'uav1' in stderr
    assert not live_children(str(tmp_path))
    # the children were stopped while still starting: quietly, no traceback in any log (the fork server, silent,
    # leaves none)
    logs = list((tmp_path / 'run' / 'logs').glob('*.log'))
    assert len(logs) == 14 and not [p.name for p in logs if 'Traceback' in p.read_text()]


def test_a_start_up_waiting_for_a_node_that_never_came_names_it_and_the_topic(repo, tmp_path, domain_factory):
    """READY waits for named peers: with uav10 never started, its neighbour says whom it waits for."""
    code, _, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--rate', 'max', '--ticks', '5',
                              '--no-record', '--only', 'uav1-9,leader,metrics,world', '--run-id', '0x77',
                              '--startup-timeout', '25')
    assert code == 1, stderr
    assert 'not READY' in stderr and 'uav10' in stderr
    assert 'uav8 waits for uav10' in stderr, stderr


def test_a_child_that_finished_but_hangs_on_exit_is_killed_and_the_run_kept(repo, tmp_path, domain_factory):
    # what a Fast DDS participant-destruction deadlock looks like from outside
    code, stdout, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--rate', 'max', '--ticks', '10',
                                   '--inject-exit-hang', '6')
    assert code == 0, stderr
    assert 'uav6 finished its run but hung in DDS shutdown (killed); its results are complete' in stderr
    # before the kill, its threads' stacks went to its log: where it hung, for whoever looks
    log = (tmp_path / 'run' / 'logs' / 'uav6.log').read_text()
    assert re.search(r'File ".*agent_node\.py", line \d+ in on_exit', log), log
    assert len(read_csv(tmp_path / 'run' / 'metrics.csv')) == 11
    assert not live_children(str(tmp_path))


def test_a_hostile_publisher_is_dropped_and_counted_and_changes_nothing(repo, tmp_path, sim60, domain_factory):
    # one of each kind every 0.1 s on /uav3 for the whole run: 500 points, uav_id 99, NaN,
    # UAV 5's plan, tick 10**9, the wrong dt (what used to crash agents or stall the metrics),
    # a valid plan of another run (what a stale publisher or a replayed bag sends), and a leader
    # state for the relay scheme from 1000 ticks ahead (it would stay the 'freshest' for good).
    # The publisher is up before bringup starts (it knows the run id in advance), so the run's
    # nodes discover it as they discover each other; UAV 3's 50 ms per solve stretches the 60
    # ticks to >= 3 s, and the tick barrier keeps the result the simulator's.
    domain, run_id = domain_factory(), 0x5EED0001
    helpers = Path(__file__).resolve().parent / 'helpers'
    hostile = start_helper([sys.executable, str(helpers / 'hostile.py'), '5', hex(run_id)], 'PUBLISHING',
                           dict(os.environ, ROS_DOMAIN_ID=str(domain)))
    try:
        run = bringup(repo, tmp_path / 'run', domain, '--rate', 'max', '--ticks', '60', '--inject-delay', '3:0.05',
                      '--run-id', hex(run_id), wait=False)
        stdout, stderr = run.communicate(timeout=300)
        # uav1, uav5, the leader, the metrics and the recorder matched it while the run flew
        read_line(hostile, 10, expect='MATCHED')
    finally:
        reap(hostile)
        stop(run)
    assert run.returncode == 0, stderr
    assert 'Traceback' not in stderr
    assert_same_run(sim60, tmp_path / 'run')      # nothing foreign in trajectories.csv or metrics.csv
    dropped = stdout[stdout.index('  invalid messages dropped: by 5 nodes'):]
    for node in ('leader', 'metrics', 'recorder', 'uav1', 'uav5'):
        assert f'    {node}: dropped ' in dropped, dropped
    line = next(x for x in dropped.splitlines() if x.startswith('    metrics:'))
    for kind in ('shape', 'uav_id', 'not-finite', 'tick', 'dt', 'run_id', 'leader_tick'):
        assert kind in line, line
    # the same counts, typed, in the run folder (the nodes' DONE statuses)
    from uav_dmpc.storage.records import read_node_counts
    nodes, drops = read_node_counts(tmp_path / 'run')
    metrics_kinds = {d.kind for d in drops if d.node == 'metrics'}
    assert {'shape', 'uav_id', 'not-finite', 'tick', 'dt', 'run_id', 'leader_tick'} <= metrics_kinds
    assert nodes['metrics'].dropped == sum(d.messages for d in drops if d.node == 'metrics') > 0
    assert nodes['uav4'].dropped == 0 and nodes['uav4'].fallbacks == 0
    assert int(re.search(r'run id (0x[0-9a-f]+)', stdout).group(1), 16) == run_id
    from uav_dmpc.storage.bag import deserialize, read_bag
    plans = [deserialize(raw, t) for _, t, _, raw in read_bag(tmp_path / 'run-bag', {'/uav3/predicted_trajectory'})]
    assert len(plans) == 61 and {p.uav_id for p in plans} == {3} and sorted(p.tick for p in plans) == list(range(61))
    assert {p.run_id for p in plans} == {run_id}


def test_a_bag_replayed_onto_a_live_swarm_is_dropped_and_changes_nothing(repo, tmp_path, sim60, domain_factory):
    # run A's bag (real time, 12 s) played in a loop into run B on the same domain and namespace:
    # every message is A's, valid in all else, for B's ticks; B must take none of them (run id).
    # The replay plays before B starts and loops until B has ended, so it overlaps the whole of B
    # however slow the machine is. It leaves out A's /swarm/status and /swarm/config: on them B
    # would see a live run in its namespace and refuse to start (test_two_runs_on_one_domain...).
    domain = domain_factory()
    code, _, stderr = bringup(repo, tmp_path / 'a', domain, '--ticks', '60')
    assert code == 0, stderr
    from uav_dmpc.storage.bag import deserialize, read_bag
    topics = sorted({t for t, *_ in read_bag(tmp_path / 'a-bag')} - {'/swarm/status', '/swarm/config'})
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    replay = start_helper([sys.executable, '-m', 'uav_dmpc.replay', str(tmp_path / 'a-bag'), '--loop',
                           '--wait-for-subscribers', '0', '--topics', *topics], 'playing ', env, cwd=repo,
                          stderr=subprocess.PIPE, text=True)
    try:
        run = bringup(repo, tmp_path / 'b', domain, '--rate', 'max', '--ticks', '60', '--inject-delay', '3:0.05',
                      wait=False)
        stdout, stderr = run.communicate(timeout=300)
    finally:
        replay.send_signal(signal.SIGINT)
        try:
            replay.communicate(timeout=30)
        finally:
            reap(replay)
        stop(run)
    assert run.returncode == 0, stderr
    assert_same_run(sim60, tmp_path / 'b')        # nothing of A in B's trajectories.csv or metrics.csv
    dropped = stdout[stdout.index('  invalid messages dropped: by '):]
    assert 'run_id' in dropped and 'recorder: dropped' in dropped, dropped
    run_id = int(re.search(r'run id (0x[0-9a-f]+)', stdout).group(1), 16)
    ids = {deserialize(raw, t).run_id for topic, t, _, raw in read_bag(tmp_path / 'b-bag')
           if t.startswith('uav_dmpc_msgs/')}
    assert ids == {run_id}


def test_sigkill_of_bringup_leaves_no_process_behind(repo, tmp_path, domain_factory):
    # bringup cannot clean up after SIGKILL: the nodes see their supervisor die (PR_SET_PDEATHSIG). Each
    # stops within its shutdown watchdog at worst (~1 s as a rule: bench/faults.py times it; a slow day's
    # clean clone took over 2 s): the bound here is the watchdog's, what a node without it would miss
    from uav_dmpc.ros.swarm_node import SHUTDOWN_WATCHDOG
    tag = str(tmp_path / 'run')
    proc = bringup(repo, tmp_path / 'run', domain_factory(), '--ticks', '200', wait=False)
    wait_for_tick0(tag, proc, poll=0.2)
    time.sleep(1.0)                              # five real-time ticks, scored and recorded
    pids = [p for p in live_children(tag) if p != proc.pid]
    assert len(pids) == 14                       # leader, 10 agents, world, metrics, recorder
    proc.kill()
    proc.wait(timeout=30)
    killed = time.monotonic()
    while any(os.path.exists(f'/proc/{p}') and not Path(f'/proc/{p}/stat').read_text().split()[2] == 'Z'
              for p in pids):
        assert time.monotonic() - killed < SHUTDOWN_WATCHDOG + 2.0, f'left running: {live_children(tag)}'
        time.sleep(0.05)
    # and they stopped cleanly: the ticks scored so far are on disk, the bag is closed and valid
    assert len(read_csv(tmp_path / 'run' / 'metrics.csv')) >= 3
    assert_bag_opens(tmp_path / 'run-bag', min_ticks=3)


def assert_flew_on_without(run, cfg, lost, from_tick, ticks):
    """Every UAV but ``lost`` flew every tick 0..ticks within (14c)-(14f); ``lost`` stopped at ``from_tick``."""
    from uav_dmpc.core.checks import check_rows
    from uav_dmpc.storage.records import read_record
    rows = read_record(run, cfg.dt).trajectories
    flown = {}
    for r in rows:
        flown.setdefault(r.uav, set()).add(r.tick)
    for uav in (0, *cfg.ids):
        if uav != lost:
            assert flown[uav] == set(range(ticks + 1)), uav
    assert flown[lost] and max(flown[lost]) < from_tick
    report = check_rows(cfg, [r for r in rows if r.uav != lost])
    assert report.ok(1e-6), report.worst
    assert report.min_inter_uav > cfg.safety.inter_uav_distance
    events = read_csv(run / 'events.csv')
    assert [(e['uav'], e['event']) for e in events] == [(lost, 'lost')]
    assert from_tick <= events[0]['tick'] <= from_tick + 1   # lost from the first tick it did not send
    return report


def test_a_lost_agent_does_not_ground_the_swarm_at_max_rate(repo, tmp_path, domain_factory):
    from uav_dmpc.core.config import load_config
    code, stdout, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--rate', 'max', '--ticks', '60',
                                   '--inject-crash', '4:20')
    assert code == 3, stderr      # completed, degraded
    assert 'uav4' in stderr and 'the swarm flies on without it' in stderr and 'Traceback' not in stderr
    assert 'DEGRADED' in stdout and 'metrics: lost uav4 from tick 20' in stdout, stdout
    from uav_dmpc.storage.records import read_node_counts
    nodes, _ = read_node_counts(tmp_path / 'run')
    assert nodes['metrics'].lost == nodes['leader'].lost == nodes['uav2'].lost == 1 and 'uav4' not in nodes
    cfg = load_config(repo / 'config' / 'paper.yaml')
    assert_flew_on_without(tmp_path / 'run', cfg, 4, 20, 60)
    for neighbour in (2, 6):        # N_4 = {2, 6} re-planned without it
        # bringup's news on /swarm/exits: at --rate max silence alone would take run.stall_timeout (30 s)
        assert 'neighbour uav4 its process died (exit code 3): lost' in (tmp_path / 'run' / 'logs' /
                                                                         f'uav{neighbour}.log').read_text()
    assert not live_children(str(tmp_path))
    # issue 18 item 1: the simulator flies the same death by the nodes' rule (core.liveness), to 0 m
    subprocess.run([sys.executable, '-m', 'uav_dmpc.sim', 'paper.yaml', '--ticks', '60', '--inject-crash', '4:20',
                    '--out', str(tmp_path / 'sim'), '--quiet'], cwd=repo, check=True, capture_output=True, timeout=300)
    assert_same_run(tmp_path / 'sim', tmp_path / 'run')


def test_a_uav_or_the_world_stopped_at_max_rate_is_waited_for_and_the_run_is_the_simulators(repo, tmp_path, sim60,
                                                                                           domain_factory):
    # --rate max keeps no clock: a process that does not run for longer than run.neighbour_timeout (a
    # loaded machine; SIGSTOP here) is slow, not dead. A clean clone on a slow day lost a live UAV so
    # and flew 1.12 m off the simulator's run. UAV 3's 50 ms per solve stretches the 60 ticks to >= 3 s.
    tag = str(tmp_path / 'run')
    proc = bringup(repo, tmp_path / 'run', domain_factory(), '--rate', 'max', '--ticks', '60', '--inject-delay',
                   '3:0.05', wait=False)
    try:
        wait_for_tick0(tag, proc, poll=0.02)
        for node in ('uav5', 'world'):
            victim = pid_of(tag, node)
            os.kill(victim, signal.SIGSTOP)
            time.sleep(1.6)                       # > run.neighbour_timeout, 1 s
            os.kill(victim, signal.SIGCONT)
        stdout, stderr = proc.communicate(timeout=300)
    finally:
        stop(proc)
    assert proc.returncode == 0, stderr
    assert_same_run(sim60, tmp_path / 'run')
    from uav_dmpc.storage.records import read_node_counts
    nodes, _ = read_node_counts(tmp_path / 'run')
    last = max(int(r['tick']) for r in read_csv(tmp_path / 'run' / 'metrics.csv'))
    assert last == 60 and not any(n.lost or n.stale_ticks or n.held_ticks for n in nodes.values()), nodes


def test_an_agent_killed_in_real_time_does_not_ground_the_swarm(repo, tmp_path, domain_factory):
    from uav_dmpc.core.config import load_config
    tag = str(tmp_path / 'run')
    proc = bringup(repo, tmp_path / 'run', domain_factory(), '--ticks', '40', wait=False)
    wait_for_tick0(tag, proc, poll=0.1)
    time.sleep(2.0)                              # ~10 ticks flown
    victim = pid_of(tag, 'uav7')
    os.kill(victim, signal.SIGKILL)
    try:
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        stop(proc)
    assert proc.returncode == 3, stderr
    last = max(r['tick'] for r in read_csv(tmp_path / 'run' / 'trajectories.csv') if r['uav'] == 7)
    assert 5 <= last <= 20                        # the kill landed ~10 ticks in
    cfg = load_config(repo / 'config' / 'paper.yaml')
    assert_flew_on_without(tmp_path / 'run', cfg, 7, last + 1, 40)
    assert 'died with exit code -9' in stderr
    logs = [p.read_text() for p in (tmp_path / 'run' / 'logs').glob('uav*.log')]   # bringup's news reached them
    assert any('neighbour uav7 its process died (exit code -9): lost' in text for text in logs)


def assert_respawned_and_rejoined(run, cfg, uav, ticks, lockstep=True):
    """``uav`` was respawned and flew with the swarm again: every UAV has every tick, (14c)-(14f) hold."""
    from uav_dmpc.core.checks import check_rows
    from uav_dmpc.storage.records import read_record
    rows = read_record(run, cfg.dt).trajectories
    assert {(r.tick, r.uav) for r in rows} == {(k, u) for k in range(ticks + 1) for u in range(11)}
    report = check_rows(cfg, rows)
    assert report.ok(1e-6), report.worst
    assert report.min_inter_uav > cfg.safety.inter_uav_distance
    events = [(e['uav'], e['event']) for e in read_csv(run / 'events.csv')]
    assert events == [(uav, 'lost'), (uav, 'rejoined')], events
    for neighbour in cfg.graph.neighbours(uav):       # they take it back as a neighbour
        assert f'neighbour uav{uav} is back' in (run / 'logs' / f'uav{neighbour}.log').read_text()
    # the rows are the world's true states; from every tick it solved, its vehicle flew its
    # command: x(k+1) = x(k) flown with u(k) (eq. 1), before the death and after the respawn
    from uav_dmpc.core.model import step
    flown = sorted((r for r in rows if r.uav == uav), key=lambda r: r.tick)
    back = next(b.tick for a, b in zip(flown, flown[1:], strict=False) if a.status != 'ok' and b.status == 'ok')
    # its first commands after the respawn may reach the world after it flew their ticks (it was
    # lost, the world ran ahead): the two are back in step within 6 ticks (a loaded machine needs more than 3:
    # the world rejoins it on its first command stamped at a tick not yet flown)
    solved = [(a, b) for a, b in zip(flown, flown[1:], strict=False) if a.status == 'ok' and not
              back <= a.tick < back + 6]
    assert sum(a.tick > back for a, _ in solved) >= 5          # it solved again after its respawn
    obeyed = [np.allclose(step([a.px, a.py, a.pz, a.vx, a.vy, a.vz], [a.ux, a.uy, a.uz], cfg.dt),
                          [b.px, b.py, b.pz, b.vx, b.vy, b.vz], atol=1e-6) for a, b in solved]
    # in real time a command that reaches the world after the next tick began is held from before
    failed = [a.tick for (a, _), ok in zip(solved, obeyed, strict=True) if not ok]
    assert not failed if lockstep else sum(obeyed) >= 0.9 * len(obeyed), (back, failed)
    resumed = (run / 'logs' / f'uav{uav}.respawn1.log').read_text()
    assert 'respawned: going on from its plan of tick' in resumed and 'done: ' in resumed
    assert 're-planning with [' in resumed               # its own neighbours taken back
    return rows


def test_respawn_restarts_a_crashed_agent_from_its_last_plan_at_max_rate(repo, tmp_path, domain_factory):
    from uav_dmpc.core.config import load_config
    # UAV 1's 200 ms per solve holds every tick to >= 200 ms: the 80 ticks after the crash last >= 16 s, time
    # for the new process to start and match (~1.5 s on a fast day; 8.5 s in a slow day's clean clone, when 50 ms
    # a tick left it 4 s and it came after the run's end)
    code, stdout, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--rate', 'max', '--ticks', '100',
                                   '--inject-crash', '4:20', '--on-agent-exit', 'respawn', '--inject-delay', '1:0.2')
    assert code == 3, stderr         # completed, degraded
    assert 'uav4 (pid' in stderr and 'respawned (pid' in stderr and 'from its plan of tick 19' in stderr
    assert 'uav4: died with exit code 3, respawned from its plan of tick 19' in stdout, stdout
    cfg = load_config(repo / 'config' / 'paper.yaml')
    assert_respawned_and_rejoined(tmp_path / 'run', cfg, 4, 100)
    assert not live_children(str(tmp_path))


def test_respawn_brings_back_an_agent_killed_in_real_time(repo, tmp_path, domain_factory):
    from uav_dmpc.core.config import load_config
    tag = str(tmp_path / 'run')
    proc = bringup(repo, tmp_path / 'run', domain_factory(), '--ticks', '60', '--on-agent-exit', 'respawn',
                   wait=False)
    wait_for_tick0(tag, proc, poll=0.1)
    time.sleep(2.0)
    victim = pid_of(tag, 'uav7')
    os.kill(victim, signal.SIGKILL)
    try:
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        stop(proc)
    assert proc.returncode == 3, stderr
    assert 'died with exit code -9; respawned' in stderr
    cfg = load_config(repo / 'config' / 'paper.yaml')
    assert_respawned_and_rejoined(tmp_path / 'run', cfg, 7, 60, lockstep=False)
    text = (tmp_path / 'run' / 'logs' / 'uav7.respawn1.log').read_text()
    assert re.search(r'(ticks behind the clock|the (world has flown its vehicle|leader is) at tick \d+): flew ticks? ',
                     text.replace('flown its vehicle to', 'flown its vehicle at'))


def test_an_agent_frozen_3_s_in_real_time_skips_to_the_current_tick(repo, tmp_path, domain_factory):
    from uav_dmpc.core.checks import check_rows
    from uav_dmpc.core.config import load_config
    from uav_dmpc.storage.records import read_record
    tag = str(tmp_path / 'run')
    proc = bringup(repo, tmp_path / 'run', domain_factory(), '--ticks', '50', wait=False)
    wait_for_tick0(tag, proc, poll=0.1)
    time.sleep(2.0)                              # ~10 ticks flown
    victim = pid_of(tag, 'uav7')
    os.kill(victim, signal.SIGSTOP)
    time.sleep(3.0)
    os.kill(victim, signal.SIGCONT)
    try:
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        stop(proc)
    text = (tmp_path / 'run' / 'logs' / 'uav7.log').read_text()
    behind = r'(?:ticks behind the clock|the world has flown its vehicle to tick \d+)'
    skips = [(int(a), int(b)) for a, b in re.findall(behind + r': flew ticks (\d+)\.\.(\d+)', text)]
    assert skips, text
    # 3 s = 15 ticks flown on the previous plan, none solved late; in one skip, or in two or three when the
    # world, slowed too on a loaded machine, had flown the vehicle to a tick short of the clock (a clean clone)
    assert len(skips) <= 3 and 12 <= sum(last - first + 1 for first, last in skips) <= 20, skips
    assert 'ticks flown on the previous plan, unsolved' in text
    events = read_csv(tmp_path / 'run' / 'events.csv')
    assert ('7', 'lost') in {(str(e['uav']), e['event']) for e in events}
    assert ('7', 'rejoined') in {(str(e['uav']), e['event']) for e in events}
    assert proc.returncode == 0, stderr          # lost, then back: the run ends whole
    # N_7: each that lost it while frozen flew with it again after. A neighbour that was itself behind the
    # clock meanwhile (a slow machine's world late with the odometry) cannot tell it was silent: core.liveness
    # restarts its clocks, it never lost uav7; at least one of them did
    lost_it = [u for u in (5, 9) if 'neighbour uav7 silent' in (tmp_path / 'run' / 'logs' / f'uav{u}.log').read_text()]
    assert lost_it
    for neighbour in lost_it:
        assert 'neighbour uav7 is back' in (tmp_path / 'run' / 'logs' / f'uav{neighbour}.log').read_text()
    cfg = load_config(repo / 'config' / 'paper.yaml')
    rows = read_record(tmp_path / 'run', cfg.dt).trajectories
    assert {(r.tick, r.uav) for r in rows} == {(k, u) for k in range(51) for u in range(11)}
    report = check_rows(cfg, rows)
    assert report.ok(1e-6), report.worst
    assert report.min_inter_uav > cfg.safety.inter_uav_distance


def test_thirty_percent_of_plans_lost_in_real_time_the_swarm_stays_safe(repo, tmp_path, domain_factory):
    from uav_dmpc.core.checks import check_rows
    from uav_dmpc.core.config import load_config
    from uav_dmpc.storage.records import read_record
    code, stdout, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--ticks', '40', '--drop-rate', '0.3',
                                   '--drop-seed', '1')
    events = read_csv(tmp_path / 'run' / 'events.csv')
    still_lost = {e['uav'] for e in events if e['event'] == 'lost'} - {e['uav'] for e in events
                                                                       if e['event'] == 'rejoined'}
    assert code == (3 if still_lost else 0), stderr     # a link silent for 1 s loses a UAV until it is heard again
    cfg = load_config(repo / 'config' / 'paper.yaml')
    rows = read_record(tmp_path / 'run', cfg.dt).trajectories
    assert {(r.tick, r.uav) for r in rows} == {(k, u) for k in range(41) for u in range(11)}
    report = check_rows(cfg, rows)
    assert report.ok(1e-6), report.worst
    assert all(m['safety'] == 1.0 for m in read_csv(tmp_path / 'run' / 'metrics.csv'))
    logs = ''.join((tmp_path / 'run' / 'logs' / f'uav{i}.log').read_text() for i in cfg.ids)
    lost = sum(int(x) for x in re.findall(r'(\d+) neighbour plans lost to --drop-rate', stdout + logs))
    received = sum(len(cfg.graph.neighbours(i)) for i in cfg.ids) * 41     # one plan per neighbour and tick
    assert 0.2 < lost / received < 0.4, lost / received
    assert 'extrapolated with eq. (8)' in logs


def test_drop_rate_is_refused_at_max_rate_and_outside_0_1(repo, tmp_path, domain_factory):
    for extra, words in ((('--rate', 'max', '--drop-rate', '0.1'), 'needs --rate realtime'),
                         (('--drop-rate', '1.5'), 'must be in [0, 1)')):
        code, _, stderr = bringup(repo, tmp_path / 'run', domain_factory(), *extra)
        assert code == 2 and words in stderr and len(stderr.strip().splitlines()) == 1, stderr


def test_twenty_stops_at_random_moments_are_twenty_clean_stops(repo, tmp_path, domain_factory):
    # start-up, discovery, flight and shut-down: wherever SIGINT or SIGTERM lands, bringup exits
    # 130 / 143, no process is left, no log holds a traceback, and a bag that was begun opens
    import random

    from rosbags.rosbag2 import Reader
    rng = random.Random(20)
    for n in range(20):
        sig = (signal.SIGINT, signal.SIGTERM)[n % 2]
        out = tmp_path / f'run{n}'
        proc = bringup(repo, out, domain_factory(), '--ticks', '30', wait=False)
        time.sleep(rng.uniform(0.2, 7.0))
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=30)
        assert proc.returncode in (128 + sig, 0), (n, stderr)   # 0: the 30 ticks were done before the signal
        assert not live_children(str(out)), n
        tracebacks = [p.name for p in (out / 'logs').glob('*.log') if 'Traceback' in p.read_text()]
        assert not tracebacks and 'Traceback' not in stderr, (n, tracebacks, stderr)
        bag = tmp_path / f'run{n}-bag'
        if bag.exists():                           # a bag that was begun is closed and opens, with what it holds
            with Reader(bag) as reader:
                counted = sum(1 for _ in reader.messages())
                assert counted == reader.message_count


def test_external_vehicles_in_flight_are_engaged_from_where_they_are(repo, tmp_path, domain_factory):
    # vehicles that are not uav_dmpc's (the helper imports none of it), in the air before the swarm
    # starts: config/scenarios/engage.yaml hovers the tracking UAVs (below the speed band), UAV 3
    # 2.06 m from an obstacle (inside d_o,saf) and UAV 5 at 2.9 m (above the height band), while
    # UAV 0 flies on at 3 m/s; tick 0 takes them wherever they are by then (issue 16, item 3)
    from uav_dmpc.core.checks import check_rows
    from uav_dmpc.core.config import load_config
    from uav_dmpc.storage.records import read_record
    domain, config = domain_factory(), repo / 'config' / 'scenarios' / 'engage.yaml'
    helper = Path(__file__).resolve().parent / 'helpers' / 'external_vehicles.py'
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain),
               FASTRTPS_DEFAULT_PROFILES_FILE=str(repo / 'config' / 'fastdds.xml'))
    vehicles = start_helper([sys.executable, str(helper), str(config)], 'READY', env, stderr=subprocess.PIPE,
                            text=True)
    try:
        # two agent processes, not ten: with 14 processes on a 2-core CI machine the commands' delay
        # (not the controller) sets the bands' excursions; bench/engage.py measures one process per UAV
        code, stdout, stderr = bringup(repo, tmp_path / 'run', domain, '--vehicles', 'external', '--ticks', '120',
                                       '--agents-per-process', '5', config=str(config.relative_to(repo)))
    finally:
        vehicles.send_signal(signal.SIGINT)
        try:
            vehicles.communicate(timeout=30)
        finally:
            reap(vehicles)
    assert code == 0, stderr                                        # no UAV lost (that would be exit 3)
    assert 'world' not in {p.stem for p in (tmp_path / 'run' / 'logs').glob('*.log')}   # no built-in world
    cfg = load_config(config)
    rows = read_record(tmp_path / 'run', cfg.dt).trajectories
    assert {(r.tick, r.uav) for r in rows} == {(k, u) for k in range(121) for u in range(11)}
    start = {r.uav: r for r in rows if r.tick == 0}
    assert np.hypot(start[3].px - 25, start[3].py - 11) < cfg.safety.obstacle_distance and start[5].pz > 2.5
    assert max(np.hypot(r.vx, r.vy) for r in start.values() if r.uav) < 0.05          # hovering at tick 0
    # from tick 10 on the plans keep every band and distance; the vehicles hold each command from
    # when it arrives until the next, so a vehicle's speed leaves the band by at most what the plan
    # itself used plus |u(k) - u(k-1)| times the command's delay (measured from the bag: the
    # recorder's receipt of cmd_accel after the tick's stamp). The machine sets the delay, the
    # controller the rest: this holds on a loaded CI machine and fails if a plan leaves the band
    from uav_dmpc.storage.bag import deserialize, read_bag
    report = check_rows(cfg, [r for r in rows if r.uav and r.tick >= 10])
    worst = dict(report.worst)
    assert worst['input (14e)'] <= 1e-6, worst
    # from tick 10 on a plan leaves the height band no further than braking at the input bound forces
    # from where the vehicle is. The vehicle may be out: on a loaded machine an agent that fell behind
    # the clock in the first ticks flew its tick-0 climb unsolved (one such CI day: 0.97 m above)
    lim = cfg.limits

    def braking(r):       # eq. (2) with u_z at its bound (14e) until v_z = 0: how far out the vehicle must go
        top = r.pz + max(r.vz, 0.0) ** 2 / (2 * -lim.input_min) - lim.height_max
        bottom = lim.height_min - (r.pz - max(-r.vz, 0.0) ** 2 / (2 * lim.input_max))
        return max(0.0, top, bottom)
    over = [(r.slack_height - braking(r), r.tick, r.uav) for r in rows if r.uav and r.tick >= 10]
    assert max(over)[0] <= 1e-3, max(over)
    cell = {(r.tick, r.uav): r for r in rows}
    ticks, delay = {}, {}                # the tick of each stamp (a plan and its command share it)
    for topic, kind, received, raw in read_bag(tmp_path / 'run-bag', {'/uav1/predicted_trajectory'} |
                                               {f'/uav{u}/cmd_accel' for u in range(1, 11)}):
        m = deserialize(raw, kind)
        stamp = m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec
        if topic.endswith('predicted_trajectory'):
            ticks[stamp] = m.tick
        else:
            delay[stamp, int(topic[4:].split('/')[0])] = (received - stamp) * 1e-9
    delay = {(ticks[stamp], u): d for (stamp, u), d in delay.items()}

    def band(v):
        return max(0.0, cfg.limits.speed_min - v, v - cfg.limits.speed_max)
    for k in range(9, 120):
        for u in range(1, 11):
            jump = np.linalg.norm([cell[k, u].ux - cell[k - 1, u].ux, cell[k, u].uy - cell[k - 1, u].uy,
                                   cell[k, u].uz - cell[k - 1, u].uz])
            # + 50 ms: the vehicles take a command at their next 50 Hz integration step (20 ms, later
            # when that timer is late on a loaded machine), their receipt after the recorder's, and
            # the odometry flown to the tick
            allowed = cell[k, u].slack_speed + jump * (delay[k, u] + 0.05) + 1e-3
            assert band(np.linalg.norm(cell[k + 1, u].velocity)) <= allowed, (k + 1, u, allowed)
    assert report.min_obstacle >= cfg.safety.obstacle_distance and report.min_inter_uav >= \
        cfg.safety.inter_uav_distance, (report.min_obstacle, report.min_inter_uav)
    # after tick 10 a solve falls back only when the machine took its time budget from it (a solve
    # preempted on a loaded CI machine), never for want of a solution, and on at most 2 % of the ticks
    from uav_dmpc.core.controller import BUDGET_STATUS
    fallbacks = [deserialize(raw, kind) for topic, kind, _, raw in read_bag(
        tmp_path / 'run-bag', {f'/uav{u}/predicted_trajectory' for u in range(1, 11)})]
    fallbacks = [m.solver_status for m in fallbacks if m.tick >= 10 and m.status != 0]
    assert len(fallbacks) <= 0.02 * 10 * 111 and all(s.startswith(BUDGET_STATUS) for s in fallbacks), fallbacks
    assert len([r for r in rows if r.uav and r.tick >= 10 and r.status != 'ok']) == len(fallbacks)
    assert max(r.px for r in rows if r.uav == 1) > 55 + 5        # past the second obstacle
    # the slack the first ticks used is in the record and the summary, never silent
    assert max(r.slack_speed for r in rows if r.tick == 0) > 0.5 and 'UAV-ticks with slack' in stdout
    # the bag holds the vehicles' odometry and the agents' commands, both ways of the loop
    topics = {t for t, *_ in read_bag(tmp_path / 'run-bag', {'/uav3/odom', '/uav3/cmd_accel'})}
    assert topics == {'/uav3/odom', '/uav3/cmd_accel'}


@pytest.mark.parametrize('scenario', ['gusty', 'windy'])
def test_seeded_disturbance_noise_and_lag_give_the_simulators_run_at_max_rate(repo, tmp_path, domain_factory,
                                                                              scenario):
    # windy: gusty's vehicles, agents with mpc.model lag, the disturbance estimate and the Kalman
    # filter (issue 17): the core's estimator flies the same in the agent nodes as in the simulator
    config = f'config/scenarios/{scenario}.yaml'
    simulate(repo, tmp_path / 'sim', 40, config=config)
    code, _, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--rate', 'max', '--ticks', '40',
                              config=config)
    assert code == 0, stderr
    assert_same_run(tmp_path / 'sim', tmp_path / 'run')
    # and the plant was not ideal: the record holds true states, not the noisy odometry the agents planned from
    from uav_dmpc.storage.bag import deserialize, read_bag
    plan3 = {m.tick: m for m in (deserialize(raw, t) for _, t, _, raw in
                                 read_bag(tmp_path / 'run-bag', {'/uav3/predicted_trajectory'}))}
    row3 = {int(r['tick']): r for r in read_csv(tmp_path / 'run' / 'trajectories.csv') if r['uav'] == 3}
    gaps = [abs(plan3[k].positions[0].x - float(row3[k]['px'])) for k in range(41)]
    assert 0 < max(gaps) < 0.3        # odometry noise 0.05 m std
    d_hat = max(abs(plan3[k].disturbance_estimate.y) for k in range(41))
    assert (d_hat > 0.02) == (scenario == 'windy') and float(row3[40]['d_hat_y']) == plan3[40].disturbance_estimate.y


def test_quadrotors_of_crazyflow_fly_the_simulators_run_at_max_rate_and_report_their_attitude(repo, tmp_path,
                                                                                              domain_factory):
    # issue 17 item 4: the world node flies the same crazyflow fleet as the simulator, and both read the
    # vehicles' body-frame odometry through one function (core.plant.read_report): the same run to 1e-9
    config = 'config/scenarios/crazyflie.yaml'
    simulate(repo, tmp_path / 'sim', 30, config=config)
    code, _, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--rate', 'max', '--ticks', '30',
                              '--agents-per-process', '5', config=config)
    assert code == 0, stderr
    assert_same_run(tmp_path / 'sim', tmp_path / 'run')
    sim = {(r['tick'], r['uav']): r for r in read_csv(tmp_path / 'sim' / 'trajectories.csv')}
    # the odometry is a quadrotor's: tilted, turning, its twist in the body frame (REP 105)
    from uav_dmpc.ros.conversions import odometry_to_state
    from uav_dmpc.storage.bag import deserialize, read_bag
    truth = [deserialize(raw, t) for _, t, _, raw in read_bag(tmp_path / 'run-bag', {'/uav3/ground_truth'})]
    tilt = max(1.0 - abs(m.pose.pose.orientation.w) for m in truth)
    assert 1e-4 < tilt < 0.05 and max(abs(m.twist.twist.angular.y) for m in truth) > 1e-3
    body_vs_world = []
    for m in truth:
        k = round((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec - truth[0].header.stamp.sec * 10**9
                   - truth[0].header.stamp.nanosec) / 0.2e9)
        row, x = sim[(k, 3)], odometry_to_state(m)
        assert np.allclose(x, [row['px'], row['py'], row['pz'], row['vx'], row['vy'], row['vz']], atol=1e-6)
        body_vs_world.append(abs(m.twist.twist.linear.z - row['vz']))
    assert max(body_vs_world) > 1e-3      # the raw twist is not the world-frame velocity


def test_a_run_folder_re_flies_from_its_config_yaml(repo, tmp_path, sim60, domain_factory):
    # issue 18, item 7: config.yaml is an input configuration (every key explicit, generated lists
    # written out, run-time overrides included): sim on it flies the same run to 0 m, from a sim
    # folder and from a bringup folder (here of a generated 25-UAV V flown with --initial-state)
    from helpers.runs import STATE_COLUMNS
    again = tmp_path / 'again-sim'
    subprocess.run([sys.executable, '-m', 'uav_dmpc.sim', str(sim60 / 'config.yaml'), '--out', str(again), '--quiet'],
                   cwd=repo, check=True, capture_output=True, timeout=600)
    assert_same_run(sim60, again)
    code, _, stderr = bringup(repo, tmp_path / 'run', domain_factory(), '--rate', 'max', '--ticks', '12',
                              '--agents-per-process', '25', '--initial-state', '4=0,-8,2.9,0,0,0',
                              config='config/scenarios/v25.yaml')
    assert code == 0, stderr
    text = (tmp_path / 'run' / 'config.yaml').read_text()
    assert 'shape:' not in text and 'generate:' not in text and 'ticks: 12' in text
    again = tmp_path / 'again-bringup'
    subprocess.run([sys.executable, '-m', 'uav_dmpc.sim', str(tmp_path / 'run' / 'config.yaml'), '--out', str(again),
                    '--quiet'], cwd=repo, check=True, capture_output=True, timeout=600)
    rows = read_csv(again / 'trajectories.csv')
    flown = read_csv(tmp_path / 'run' / 'trajectories.csv')
    assert len(rows) == len(flown) == 13 * 26
    assert max(abs(a[c] - b[c]) for a, b in zip(rows, flown, strict=True) for c in STATE_COLUMNS) == 0.0
    assert next(r for r in rows if r['tick'] == 0 and r['uav'] == 4)['pz'] == 2.9   # the override, kept


def test_a_scripted_mission_at_max_rate_is_the_simulators_and_bad_commands_change_nothing(repo, tmp_path,
                                                                                        domain_factory):
    """Issue 19: a path turning 90 degrees, an obstacle 6 m ahead, one crossing at 1 m/s, V -> line -> circle.

    A helper sends bad commands meanwhile (a formation of another swarm, a negative radius, ...): each
    is refused and counted, and the run is the simulator's to 1e-9 m.
    """
    config = 'config/scenarios/mission.yaml'
    simulate(repo, tmp_path / 'sim', 475, config=config)
    domain = domain_factory()
    helper = start_helper([sys.executable, str(Path(__file__).resolve().parent / 'helpers' / 'bad_commands.py')],
                          'READY', dict(os.environ, ROS_DOMAIN_ID=str(domain)), cwd='/')
    try:
        code, stdout, stderr = bringup(repo, tmp_path / 'run', domain, '--rate', 'max', config=config)
        read_line(helper, 60, expect='SENT')
    finally:
        reap(helper)
    assert code == 0, stderr
    assert_same_run(tmp_path / 'sim', tmp_path / 'run')
    events = read_csv(tmp_path / 'run' / 'events.csv')
    applied = [(e['tick'], e['event']) for e in events if e['event'].startswith('command')]
    assert applied == [(5, 'command path'), (40, 'command obstacles'), (100, 'command obstacles'),
                       (250, 'command formation'), (360, 'command formation')]
    refused = sorted(e['detail'] for e in events if e['event'].startswith('refused'))
    assert len(refused) == 5 and any('negative radius' in r for r in refused), refused
    assert any("the formation's ids [1, 2] are not the run's UAVs" in r for r in refused), refused
    from uav_dmpc.storage.records import read_node_counts
    nodes, _ = read_node_counts(tmp_path / 'run')
    assert nodes['leader'].dropped == 5
    # the done-means of issue 19, at every tick of the run
    from uav_dmpc.core.config import load_config
    cfg = load_config(repo / config)
    metrics = read_csv(tmp_path / 'run' / 'metrics.csv')
    assert min(m['min_inter_uav_distance'] for m in metrics) >= cfg.safety.inter_uav_distance
    assert min(m['min_obstacle_distance'] for m in metrics) >= cfg.safety.obstacle_distance   # to the surfaces
    e12 = [m['position_matching'] for m in metrics]
    for change in (250, 360):
        assert max(e12[change:change + 100]) > 0.99, change           # within 20 s of each formation change
    rows = read_csv(tmp_path / 'run' / 'trajectories.csv')
    leader = {r['tick']: np.array([r['px'], r['py'], r['pz']]) for r in rows if r['uav'] == 0}
    for w in cfg.commands[0].waypoints:
        assert min(np.linalg.norm(p - w) for p in leader.values()) < 2.0, w
    scene = cfg.scene()                               # UAV 0 too keeps off the obstacles' true positions
    for k, p in sorted(leader.items()):
        scene.at(k)
        if scene.obstacles:
            gap = np.linalg.norm(scene.obstacle_positions(k)[:, 0] - p[:2], axis=1) - scene.radii
            assert gap.min() >= cfg.safety.obstacle_distance, k


PLAIN_COMMAND_PUBLISHER = '''
import sys, time
import rclpy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from uav_dmpc_msgs.msg import Formation
rclpy.init()
node = rclpy.create_node('operator')
pub = node.create_publisher(Path, '/swarm/path', 10)
formation = node.create_publisher(Formation, '/swarm/formation', 10)
end = time.monotonic() + 30
while (pub.get_subscription_count() < 1 or formation.get_subscription_count() < 1) and time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
for z in (9.0, 2.0):     # a pose above the height band (refused), then a good path
    msg = Path()
    msg.header.frame_id = 'world'
    for x, y in ((40.0, -10.0), (40.0, -40.0)):
        pose = PoseStamped()
        pose.header.frame_id = 'world'
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = x, y, z
        msg.poses.append(pose)
    pub.publish(msg)
    time.sleep(0.3)
time.sleep(1.0)
formation.publish(Formation(shape='line', spacing=5.0, reassign=True))
time.sleep(0.3)
print('sent', flush=True)
node.destroy_node()
rclpy.shutdown()
'''


def test_commands_sent_live_apply_at_the_next_tick_and_a_bad_one_is_refused_and_counted(repo, tmp_path,
                                                                                         domain_factory):
    """Issue 19: commands sent live from other processes, in real time.

    A plain rclpy publisher (no uav_dmpc) sends paths and a formation, the command tool a stop and
    obstacles: each is flown from the next tick, and is in events.csv at it.
    """
    domain = domain_factory()
    tag = str(tmp_path / 'run')
    proc = bringup(repo, tmp_path / 'run', domain, '--ticks', '100', '--no-record', wait=False)
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain)}
    try:
        wait_for_tick0(tag, proc)
        sent = subprocess.run([sys.executable, '-c', PLAIN_COMMAND_PUBLISHER], env=env, capture_output=True,
                              text=True, timeout=60, cwd='/')
        assert sent.returncode == 0 and 'sent' in sent.stdout, sent.stderr
        stopped = subprocess.run([sys.executable, '-m', 'uav_dmpc.command', 'stop', '--timeout', '30'], env=env,
                                 capture_output=True, text=True, timeout=60)
        assert stopped.returncode == 0 and 'stop from tick' in stopped.stdout, stopped.stderr
        sent = subprocess.run([sys.executable, '-m', 'uav_dmpc.command', 'obstacles', '25,11,0', '55,-6,0.5',
                               '45,-30,0.5,0,1', '--timeout', '30'], env=env, capture_output=True, text=True,
                              timeout=60)
        assert sent.returncode == 0 and 'sent 3 obstacles to /swarm/obstacles' in sent.stdout, sent.stderr
        proc.communicate(timeout=300)
    finally:
        stop(proc)
    assert proc.returncode == 0
    leader = (tmp_path / 'run' / 'logs' / 'leader.log').read_text()
    assert 'dropped a message on /swarm/path: pose 0 of the path is at z = 9 m, outside the height band' in leader
    path_tick = int(re.search(r'path \(40, -10, 2\) \(40, -40, 2\): from tick (\d+)', leader)[1])
    stop_tick = int(re.search(r'stop: from tick (\d+)', leader)[1])
    formation_tick = int(re.search(r'formation line spacing 5 m, reassigned: from tick (\d+)', leader)[1])
    obstacles_tick = int(re.search(r'obstacles \(3\) .* v \(0, 1\): from tick (\d+)', leader)[1])
    assert 0 < path_tick < formation_tick < stop_tick < obstacles_tick < 100
    rows = read_csv(tmp_path / 'run' / 'events.csv')
    events = {(e['tick'], e['event']) for e in rows}
    assert {(path_tick, 'command path'), (stop_tick, 'command stop'), (formation_tick, 'command formation'),
            (obstacles_tick, 'command obstacles')} <= events
    # a loaded machine can score a tick (overdue) before its command reached the metrics: the record says so
    detail = next(e['detail'] for e in rows if e['event'] == 'command formation')
    late = re.search(r'scored from tick (\d+)', detail)
    scored_tick = int(late[1]) if late else formation_tick
    # scored against the line from its tick: E1,2 of the recorded states against the new formation, not the old
    from uav_dmpc.core.config import load_config
    from uav_dmpc.core.metrics import SwarmEvaluator
    from uav_dmpc.core.mission import Command
    from uav_dmpc.core.scene import FormationChange
    cfg = load_config(tmp_path / 'run' / 'config.yaml')
    at = {r['uav']: np.array([r[c] for c in ('px', 'py', 'pz', 'vx', 'vy', 'vz')])
          for r in read_csv(tmp_path / 'run' / 'trajectories.csv') if r['tick'] == scored_tick}
    old, new = SwarmEvaluator(cfg), SwarmEvaluator(cfg)
    new.scene.command(Command(scored_tick, 'formation', formation=FormationChange('line', 5.0, reassign=True)))
    scores = [e.evaluate(at[0], {i: x for i, x in at.items() if i}, scored_tick).position_matching
              for e in (old, new)]
    recorded = next(m['position_matching'] for m in read_csv(tmp_path / 'run' / 'metrics.csv')
                    if m['tick'] == scored_tick)
    assert abs(recorded - scores[1]) < 0.02 < abs(scores[0] - scores[1]) - 0.1, (recorded, scores)
    rows = sorted((r for r in read_csv(tmp_path / 'run' / 'trajectories.csv') if r['uav'] == 0),
                  key=lambda r: r['tick'])
    speed = [float(np.hypot(r['vx'], r['vy'])) for r in rows]
    assert abs(speed[stop_tick] - 3.0) < 0.05 and speed[stop_tick + 1] < speed[stop_tick] - 0.1   # braking from it
    assert abs(speed[-1] - 1.0) < 1e-6                                     # V_min: stopped, as the band allows
    assert rows[path_tick]['vy'] == 0 and rows[stop_tick]['vy'] < -0.1     # it turned to the path's first pose
    heading = [np.arctan2(r['vy'], r['vx']) for r in rows]
    assert abs(heading[-1] - heading[stop_tick + 1]) < 1e-6                # and the stop holds its heading
    from uav_dmpc.storage.records import read_node_counts
    nodes, _ = read_node_counts(tmp_path / 'run')
    assert nodes['leader'].dropped == 1


def test_an_agent_stopped_for_good_is_killed_the_grace_after_the_others_and_said(repo, tmp_path, domain_factory):
    # a node that never finishes (SIGSTOP here, a deadlock elsewhere) is killed EXIT_GRACE after the leader
    # and the metrics finished, and bringup says what it last saw of it: state T, no DONE, its last plan
    tag = str(tmp_path / 'run')
    proc = bringup(repo, tmp_path / 'run', domain_factory(), '--ticks', '20', '--on-agent-exit', 'respawn',
                   '--no-record', wait=False)
    try:
        wait_for_tick0(tag, proc, poll=0.1)
        time.sleep(1.0)                              # ~5 ticks flown
        os.kill(pid_of(tag, 'uav7'), signal.SIGSTOP)
        _, stderr = proc.communicate(timeout=120)
    finally:
        stop(proc)
    assert proc.returncode == 3, stderr          # completed, degraded: the swarm flew on without uav7
    said = re.search(r'uav7 did not finish its run 10 s after the others \((.*)\): killed; log (\S+), with its stacks',
                     stderr)
    assert said, stderr
    assert re.fullmatch(r'state T, [\d.]+ s of CPU; uav7 plan of tick \d+; DONE from none of its nodes',
                        said.group(1)), said.group(1)
    assert said.group(2) == str(tmp_path / 'run' / 'logs' / 'uav7.log')
    assert not live_children(tag)
