"""Faults a real swarm meets, injected for real, and what the swarm does: the figures of docs/reliability.md.

1. An agent crashes at tick 20 of a --rate max run (--inject-crash 4:20).
2. An agent is killed (SIGKILL) 2 s into a real-time run.
3. A hostile publisher sends six kinds of invalid plans on /uav3 during a --rate max run.
4. bringup itself is killed (SIGKILL) during a real-time run.
5. An agent is frozen (SIGSTOP) for 3 s of a real-time run, then resumed (SIGCONT).
6. An agent is killed (SIGKILL) 2 s into a real-time run with --on-agent-exit respawn.
7. A real-time run's bag is replayed (rate 1) onto a --rate max run on the same domain.
8. An agent, then the world, stopped (SIGSTOP) 1.6 s each during a --rate max run: slow, not dead.

For each: how long until the others re-planned without the lost UAV (from the nodes' own log
stamps), the exit code, the min distances of the UAVs that flew on, E1,2 at the end, the drops.

    python bench/faults.py [--domain-id 88] [--fault N ...]
"""
import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from uav_dmpc.cli.common import Progress  # noqa: E402
from uav_dmpc.core.checks import check_rows  # noqa: E402
from uav_dmpc.core.config import load_config  # noqa: E402
from uav_dmpc.storage.records import read_csv, read_node_counts, read_record  # noqa: E402

CFG = load_config(REPO / 'config' / 'paper.yaml')
STAMP = re.compile(r'^\[\w+\] \[(\d+\.\d+)\] \[(\w+)\]: (.*)$')


def start(out, domain, *extra):
    cmd = [sys.executable, '-m', 'uav_dmpc.bringup', 'paper.yaml', '--domain-id', str(domain), '--out', str(out),
           '--no-progress', *extra]
    return subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def log_lines(out, pattern):
    """(unix time, node, text) of every log line of the run matching ``pattern``."""
    found = []
    for path in (out / 'logs').glob('*.log'):
        for line in path.read_text(errors='replace').splitlines():
            m = STAMP.match(line)
            if m and re.search(pattern, m.group(3)):
                found.append((float(m.group(1)), m.group(2), m.group(3)))
    return sorted(found)


def processes_of(out):
    """Pid -> command line of every live process whose command line names the run folder ``out``."""
    found = {}
    for p in filter(str.isdigit, os.listdir('/proc')):
        try:
            cmd = Path(f'/proc/{p}/cmdline').read_text(errors='replace')
        except OSError:
            continue
        if str(out) in cmd:
            found[int(p)] = cmd
    return found


def wait_for_tick0(out, proc):
    log = out / 'logs' / 'leader.log'
    end = time.monotonic() + 60
    while not (log.exists() and 'tick 0' in log.read_text()):
        if proc.poll() is not None or time.monotonic() > end:
            raise SystemExit(f'the run did not start: {proc.communicate()[1]}')
        time.sleep(0.05)


def start_flying(out, domain, seconds, *extra):
    """A real-time run that has flown ``seconds`` since tick 0."""
    proc = start(out, domain, *extra)
    wait_for_tick0(out, proc)
    time.sleep(seconds)
    return proc


def flew_on(out, lost):
    rows = [r for r in read_record(out, CFG.dt).trajectories if r.uav != lost]
    report = check_rows(CFG, rows)
    metrics = read_csv(out / 'metrics.csv')
    return (f'constraints {"hold" if report.ok() else "VIOLATED"}, min inter-UAV {report.min_inter_uav:.2f} m, '
            f'min neighbours {report.min_neighbour:.2f} m, min obstacle {report.min_obstacle:.2f} m, '
            f'fallbacks {report.fallbacks}, E1,2 at the end {metrics[-1]["position_matching"]:.4f}')


def replan_delay(out, victim, since):
    lost = log_lines(out, rf'neighbour {victim} (silent|its process died)')
    barrier = log_lines(out, rf'^tick \d+: {victim} (silent|its process died)')
    first = min((t for t, _, _ in lost), default=None)
    b = min((t for t, _, _ in barrier), default=None)
    return (f'neighbours re-planned without {victim} {first - since:.2f} s after it stopped '
            f'({", ".join(sorted({n for _, n, _ in lost}))}); leader/metrics stopped waiting after '
            f'{b - since:.2f} s' if first and b else 'no re-plan logged')


def difference_to_simulator(base, out, ticks):
    """The largest state difference (m, m/s) between the run in ``out`` and the simulator's ``ticks`` ticks."""
    sim = base / f'sim{ticks}'
    if not sim.exists():
        subprocess.run([sys.executable, '-m', 'uav_dmpc.sim', 'paper.yaml', '--ticks', str(ticks), '--out', str(sim),
                        '--quiet'], cwd=REPO, check=True, capture_output=True)
    a = {(r.tick, r.uav): r for r in read_record(sim, CFG.dt).trajectories}
    return max(abs(getattr(r, c) - getattr(a[(r.tick, r.uav)], c)) for r in read_record(out, CFG.dt).trajectories
               for c in ('px', 'py', 'pz', 'vx', 'vy', 'vz'))


def crash_at_max_rate(base, domain):
    out = base / 'crash'
    proc = start(out, domain, '--rate', 'max', '--ticks', '100', '--inject-crash', '4:20')
    _, stderr = proc.communicate(timeout=300)
    crashed = log_lines(out, 'crashing at tick 20')[0][0]
    print(f'1. agent crash, --rate max: exit {proc.returncode}; {replan_delay(out, "uav4", crashed)}')
    print(f'   {flew_on(out, 4)}')


def kill_in_real_time(base, domain):
    out = base / 'kill'
    proc = start_flying(out, domain, 2.0, '--ticks', '100')
    victim = next(p for p, cmd in processes_of(out).items() if '__node:=uav7' in cmd)
    killed = time.time()
    os.kill(victim, signal.SIGKILL)
    proc.communicate(timeout=300)
    print(f'2. agent SIGKILL, real time: exit {proc.returncode}; {replan_delay(out, "uav7", killed)}')
    print(f'   {flew_on(out, 7)}')


def hostile_publisher(base, domain):
    out = base / 'hostile'
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    run_id = '0x5eed0001'      # the hostile publisher copies the run's id (anyone can read it off a plan)
    hostile = subprocess.Popen([sys.executable, str(REPO / 'test' / 'helpers' / 'hostile.py'), '5', run_id], env=env,
                               stdout=subprocess.PIPE, text=True)
    if hostile.stdout is None or not hostile.stdout.readline().startswith('PUBLISHING'):   # up before the run
        raise SystemExit('the hostile publisher did not start')
    proc = start(out, domain, '--rate', 'max', '--ticks', '60', '--inject-delay', '3:0.05', '--record',
                 str(base / 'hostile-bag'), '--run-id', run_id)
    stdout, _ = proc.communicate(timeout=300)
    hostile.kill()
    worst = difference_to_simulator(base, out, 60)
    drops = [line.strip() for line in stdout.splitlines() if ': dropped ' in line]
    print(f'3. hostile publisher (7 kinds every 0.1 s on /uav3), --rate max: exit {proc.returncode}; largest state '
          f'difference to the simulator {worst:.3g} m')
    for line in drops:
        print(f'   {line}')


def kill_bringup(base, domain):
    out = base / 'killbringup'
    proc = start_flying(out, domain, 1.0, '--ticks', '200')
    children = [p for p in processes_of(out) if p != proc.pid]
    proc.kill()
    proc.wait()
    t0 = time.monotonic()

    def alive(p):
        try:
            return Path(f'/proc/{p}/stat').read_text().split()[2] != 'Z'
        except OSError:
            return False
    while any(alive(p) for p in children) and time.monotonic() - t0 < 30:
        time.sleep(0.01)
    print(f'4. SIGKILL of bringup: its {len(children)} children gone after {time.monotonic() - t0:.2f} s; '
          f'{len(read_csv(out / "metrics.csv"))} ticks scored and written, bag '
          f'{"closed" if (out / "bag" / "metadata.yaml").exists() else "NOT closed"}')


def freeze_in_real_time(base, domain):
    out = base / 'freeze'
    proc = start_flying(out, domain, 2.0, '--ticks', '100')
    victim = next(p for p, cmd in processes_of(out).items() if '__node:=uav7' in cmd)
    os.kill(victim, signal.SIGSTOP)
    time.sleep(3.0)
    resumed = time.time()
    os.kill(victim, signal.SIGCONT)
    proc.communicate(timeout=300)
    skip = log_lines(out, r'ticks behind the clock: flew')
    back = [t for t, n, text in log_lines(out, 'neighbour uav7 is back')]
    events = [(e['tick'], e['event']) for e in read_csv(out / 'events.csv') if e['uav'] == 7]
    print(f'5. agent frozen 3 s, real time: exit {proc.returncode}; after SIGCONT it '
          f'{skip[0][2].split(": ", 1)[1] if skip else "did not skip"} ({skip[0][0] - resumed:.2f} s after it); '
          f'neighbours took it back {max(back) - resumed:.2f} s after it; metrics events {events}')
    rows = read_record(out, CFG.dt).trajectories
    report = check_rows(CFG, rows)
    print(f'   every UAV every tick: {len(rows) == 11 * 101}; constraints {"hold" if report.ok() else "VIOLATED"}, '
          f'min inter-UAV {report.min_inter_uav:.2f} m, min obstacle {report.min_obstacle:.2f} m')


def respawn_in_real_time(base, domain):
    out = base / 'respawn'
    proc = start_flying(out, domain, 2.0, '--ticks', '100', '--on-agent-exit', 'respawn')
    victim = next(p for p, cmd in processes_of(out).items() if '__node:=uav7' in cmd)
    killed = time.time()
    os.kill(victim, signal.SIGKILL)
    _, stderr = proc.communicate(timeout=300)
    started = log_lines(out, 'respawned: going on')
    solved = log_lines(out, r'^tick \d+: re-planning with \[5, 9\]')
    back = [t for t, n, text in log_lines(out, 'neighbour uav7 is back')]
    rows = read_record(out, CFG.dt).trajectories
    report = check_rows(CFG, rows)
    print(f'6. agent SIGKILL, real time, --on-agent-exit respawn: exit {proc.returncode}; the new process up '
          f'{started[0][0] - killed:.2f} s after the kill, its neighbours took it back after '
          f'{max(back) - killed:.2f} s, '
          f'it flew with both of them again after {solved[0][0] - killed:.2f} s' if started and back and solved else
          f'6. respawn: not seen ({stderr[-300:]})')
    print(f'   every UAV every tick: {len(rows) == 11 * 101}; constraints {"hold" if report.ok() else "VIOLATED"}, '
          f'min inter-UAV {report.min_inter_uav:.2f} m, min obstacle {report.min_obstacle:.2f} m')


def replayed_bag(base, domain):
    first = base / 'first'
    proc = start(first, domain, '--ticks', '60')
    proc.communicate(timeout=300)
    out = base / 'replayed-onto'
    proc = start(out, domain, '--rate', 'max', '--ticks', '60', '--inject-delay', '3:0.05')
    wait_for_tick0(out, proc)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    replay = subprocess.Popen([sys.executable, '-m', 'uav_dmpc.replay', str(first / 'bag')], cwd=REPO, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    stdout, _ = proc.communicate(timeout=300)
    replay.send_signal(signal.SIGINT)
    replay.wait()
    worst = difference_to_simulator(base, out, 60)
    dropped = sum(d.messages for d in read_node_counts(out)[1] if d.kind == 'run_id')
    print(f'7. a bag replayed onto a live --rate max run: exit {proc.returncode}; largest state difference to the '
          f'simulator {worst:.3g} m; {dropped} messages of the other run dropped (run_id), over all nodes')


def stopped_at_max_rate(base, domain):
    out = base / 'stopped'
    proc = start(out, domain, '--rate', 'max', '--ticks', '60', '--inject-delay', '3:0.05')
    wait_for_tick0(out, proc)
    pids = processes_of(out)
    for node in ('uav5', 'world'):
        victim = next(p for p, cmd in pids.items() if f'__node:={node}' in cmd)
        os.kill(victim, signal.SIGSTOP)
        time.sleep(1.6)
        os.kill(victim, signal.SIGCONT)
    proc.communicate(timeout=300)
    worst = difference_to_simulator(base, out, 60)
    nodes = read_node_counts(out)[0]
    lost = sum(n.lost for n in nodes.values())
    stale = sum(n.stale_ticks + n.held_ticks for n in nodes.values())
    print(f'8. an agent, then the world, stopped 1.6 s each, --rate max: exit {proc.returncode}; largest state '
          f'difference to the simulator {worst:.3g} m; UAVs lost {lost}, stale or held ticks {stale}')


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--domain-id', type=int, default=88)
    ap.add_argument('--fault', type=int, action='append', metavar='N', help='only fault N (1-8; repeatable)')
    ns = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        faults = (crash_at_max_rate, kill_in_real_time, hostile_publisher, kill_bringup, freeze_in_real_time,
                  respawn_in_real_time, replayed_bag, stopped_at_max_rate)
        progress = Progress()
        for n, fault in enumerate(faults):
            if ns.fault and n + 1 not in ns.fault:
                continue
            progress.update(f'fault {n + 1}/{len(faults)}: {fault.__name__.replace("_", " ")} ...')
            fault(base, ns.domain_id + n)
            progress.end()


if __name__ == '__main__':
    main()
