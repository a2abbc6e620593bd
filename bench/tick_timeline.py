"""Where a --rate max tick waits: the order of a tick's messages, read from a run's bag (issue 20).

Flies config/paper.yaml with bringup at --rate max with its bag (or reads the bag given), and
prints, as medians and 90th percentiles over the ticks between 20 and 20 before the end, each
message's time as the recorder received it, from the leader's plan of its tick: the vehicles'
odometry (first and last), the agents' plans (first and last), their last command, the leader's
next plan after the last agent plan, and the tick's whole length. The recorder's hop is in every
figure alike.

    python bench/tick_timeline.py [--ticks 300] [--agents-per-process 5] [--bag RUN/bag] [--domain-id 96]
"""
import argparse
import statistics
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from uav_dmpc.core.config import load_config  # noqa: E402
from uav_dmpc.ros.cdr import read_accel_stamped, read_odometry, read_trajectory  # noqa: E402
from uav_dmpc.storage.bag import read_bag  # noqa: E402

CONFIG = REPO / 'config' / 'paper.yaml'


def fly(ticks: int, per_process: int, domain: int) -> Path:
    out = Path(tempfile.mkdtemp(prefix='bench-timeline-')) / 'run'
    proc = subprocess.run([sys.executable, '-m', 'uav_dmpc.bringup', str(CONFIG), '--rate', 'max', '--ticks',
                           str(ticks), '--out', str(out), '--no-progress', '--no-report', '--domain-id', str(domain),
                           '--agents-per-process', str(per_process)], cwd=REPO, capture_output=True, text=True,
                          timeout=900)
    if proc.returncode:
        raise SystemExit(f'bringup failed ({proc.returncode}): {proc.stderr.strip().splitlines()[-1:]}')
    return out / 'bag'


def timeline(bag: Path, dt: float) -> dict[int, dict[str, list[int]]]:
    """The recorder's receive times (ns) of each tick's messages, by kind."""
    events: dict[int, dict[str, list[int]]] = defaultdict(lambda: defaultdict(list))
    epoch = None
    stamped = []
    for topic, _, t, raw in read_bag(bag):
        if topic.endswith('/predicted_trajectory'):
            plan = read_trajectory(raw, 10_000)
            if plan.uav_id == 0 and epoch is None:
                epoch = plan.header.stamp.sec * 10**9 + plan.header.stamp.nanosec - round(plan.tick * dt * 1e9)
            events[plan.tick]['leader' if plan.uav_id == 0 else 'plans'].append(t)
        elif topic.endswith(('/odom', '/cmd_accel')):     # their tick from their stamps (a command's is its plan's)
            odometry = topic.endswith('/odom')
            stamp = (read_odometry(raw) if odometry else read_accel_stamped(raw)).header.stamp
            stamped.append(('odometry' if odometry else 'commands', stamp.sec * 10**9 + stamp.nanosec, t))
    if epoch is None:
        raise SystemExit(f'{bag}: no plan of the leader')
    for kind, stamp_ns, t in stamped:
        events[round((stamp_ns - epoch) / (dt * 1e9))][kind].append(t)
    return events


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--ticks', type=int, default=300)
    ap.add_argument('--agents-per-process', type=int, default=5)
    ap.add_argument('--bag', type=Path, help="a --rate max run's bag of config/paper.yaml (else one is flown)")
    ap.add_argument('--domain-id', type=int, default=96)
    ns = ap.parse_args()
    cfg = load_config(CONFIG)
    bag = ns.bag or fly(ns.ticks, ns.agents_per_process, ns.domain_id)
    events = timeline(bag, cfg.dt)
    last = max(events)
    rows: dict[str, list[float]] = defaultdict(list)
    for k in range(20, last - 20):
        now, after = events[k], events[k + 1]
        if not (now['leader'] and after['leader'] and len(now['plans']) == len(cfg.ids) and now['odometry']
                and now['commands']):
            continue
        start = now['leader'][0]
        for name, t in (('odometry, first', min(now['odometry'])), ('odometry, last', max(now['odometry'])),
                        ('agents\' plans, first', min(now['plans'])), ('agents\' plans, last', max(now['plans'])),
                        ('agents\' commands, last', max(now['commands'])), ('the next tick (its leader plan)',
                                                                           after['leader'][0])):
            rows[name].append((t - start) / 1e6)
        rows['the leader after the last plan'].append((after['leader'][0] - max(now['plans'])) / 1e6)
    if not rows:
        raise SystemExit(f'{bag}: no whole tick between 20 and {last - 20}')
    print(f'{bag}: {len(rows["odometry, first"])} ticks; ms from the leader\'s plan of the tick, as the recorder '
          f'received each message')
    print('| message | median ms | 90th percentile ms |')
    print('|---|---|---|')
    for name, values in rows.items():
        ordered = sorted(values)
        print(f'| {name} | {statistics.median(values):.2f} | {ordered[int(0.9 * (len(ordered) - 1))]:.2f} |')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
