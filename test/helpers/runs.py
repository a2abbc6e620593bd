"""Running the tools as a user does (separate processes) and comparing what they wrote."""
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uav_dmpc.storage.records import read_csv

STATE_COLUMNS = ('px', 'py', 'pz', 'vx', 'vy', 'vz', 'ux', 'uy', 'uz')
METRIC_COLUMNS = ('velocity_consistency', 'position_matching', 'communication_equilibrium', 'safety',
                  'velocity_alignment_baseline', 'position_matching_baseline',
                  'min_inter_uav_distance', 'min_obstacle_distance')


def bringup(repo, out, domain, *extra, wait=True, config='config/paper.yaml', record=None, report=False):
    """A bringup run; it records to ``record`` (default OUT/../<name>-bag, never into the repo).

    No report.html unless ``report`` (bringup's default; test_view tests it): it adds ~1 s a run.
    """
    record = record or Path(out).parent / f'{Path(out).name}-bag'
    cmd = [sys.executable, '-m', 'uav_dmpc.bringup', str(repo / config), '--domain-id', str(domain),
           '--out', str(out), '--no-progress', '--record', str(record), *([] if report else ['--no-report']), *extra]
    proc = subprocess.Popen(cmd, cwd=repo, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if wait:
        try:
            stdout, stderr = proc.communicate(timeout=300)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGINT)     # bringup stops its children; never leave a run behind
            stdout, stderr = proc.communicate(timeout=30)
            pytest.fail(f'bringup did not finish within 300 s:\n{stderr}')
        return proc.returncode, stdout, stderr
    STARTED.append(proc)
    return proc


STARTED = []   # every bringup started with wait=False; conftest stops those still running after each test


def stop_started():
    while STARTED:
        stop(STARTED.pop())


def stop(proc, timeout=30):
    """Stop a bringup started with wait=False if it still runs (a test never leaves a swarm behind)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate(timeout=30)


def simulate(repo, out, ticks, config='config/paper.yaml'):
    subprocess.run([sys.executable, '-m', 'uav_dmpc.sim', str(repo / config), '--ticks', str(ticks),
                    '--out', str(out), '--quiet'], cwd=repo, check=True, capture_output=True, timeout=600)


def assert_same_run(a, b):
    ta = {(r['tick'], r['uav']): r for r in read_csv(a / 'trajectories.csv')}
    tb = {(r['tick'], r['uav']): r for r in read_csv(b / 'trajectories.csv')}
    assert ta.keys() == tb.keys()
    worst = max(abs(ta[k][c] - tb[k][c]) for k in ta for c in STATE_COLUMNS)
    assert worst <= 1e-9, divergence(ta, tb, b, worst)          # m and m/s: the same run
    assert all(ta[k]['status'] == tb[k]['status'] for k in ta)
    ma, mb = read_csv(a / 'metrics.csv'), read_csv(b / 'metrics.csv')
    assert [m['tick'] for m in ma] == [m['tick'] for m in mb]
    for x, y in zip(ma, mb, strict=True):
        for c in METRIC_COLUMNS:
            assert x[c] == y[c] or abs(x[c] - y[c]) <= 1e-9, (x['tick'], c, x[c], y[c])


def assert_same_start(a, b, least):
    """The run in ``b``, stopped early, flew its ticks as the longer run in ``a``: ``least`` ticks or more, whole."""
    ta = {(r['tick'], r['uav']): r for r in read_csv(a / 'trajectories.csv')}
    tb = {(r['tick'], r['uav']): r for r in read_csv(b / 'trajectories.csv')}
    uavs = {u for _, u in ta}
    whole = sorted(k for k in {k for k, _ in tb} if all((k, u) in tb for u in uavs))
    assert len(whole) >= least and whole == list(range(len(whole))), (least, whole)
    flown = {(k, u): ta[k, u] for k in whole for u in uavs}
    worst = max(abs(flown[k][c] - tb[k][c]) for k in flown for c in STATE_COLUMNS)
    assert worst <= 1e-9, divergence(flown, tb, b, worst)
    assert all(flown[k]['status'] == tb[k]['status'] for k in flown)


def divergence(ta, tb, folder, worst):
    """What a failed equality says: how far, from which (tick, uav), and what the run's nodes counted."""
    first = min(k for k in ta if max(abs(ta[k][c] - tb[k][c]) for c in STATE_COLUMNS) > 1e-9)
    counts = (folder / 'nodes.csv').read_text() if (folder / 'nodes.csv').exists() else '(no nodes.csv)'
    return f'{worst:.3g} m apart; first at (tick, uav) {first}; nodes.csv of {folder}:\n{counts}'


def assert_bag_opens(path, min_ticks):
    from rosbags.highlevel import AnyReader
    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.topic == '/swarm/metrics']
        assert sum(1 for _ in reader.messages(connections=conns)) >= min_ticks


def live_children(tag):
    out = subprocess.run(['pgrep', '-f', tag], capture_output=True, text=True)
    return [int(p) for p in out.stdout.split()]


def wait_for_tick0(out, proc, poll=0.1, timeout=60, log='leader.log'):
    """Wait until the run in ``out`` has begun tick 0 (its leader's log says so); fail if it ends first.

    ``log``: the leader's process's log (metrics-world-leader.log with --compose-nodes).
    """
    log = Path(out) / 'logs' / log
    deadline = time.monotonic() + timeout
    while not (log.exists() and 'tick 0' in log.read_text()):
        assert time.monotonic() < deadline and proc.poll() is None, 'the run did not start'
        time.sleep(poll)


def pid_of(tag, node):
    """The pid of node ``node`` (e.g. uav7) of the run whose files lie under ``tag``."""
    return next(p for p in live_children(tag) if f'__node:={node}' in Path(f'/proc/{p}/cmdline').read_text())
