"""Wall time and memory of a distributed run.

1. A 150-tick `--rate max` run of config/paper.yaml: start-up (processes + discovery) and
   ticks, and the peak RSS of every process (sampled from /proc every 0.1 s).
2. A 150-tick real-time run: wall time of the ticks against the 30 s of 150 dt, and the
   late plans counted by the agents.

    python bench/distributed_run.py [--ticks 150] [--skip-realtime]
"""
import argparse
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from proc_tree import watch  # noqa: E402

from uav_dmpc.cli.common import Progress  # noqa: E402
from uav_dmpc.storage.records import read_node_counts, read_timing  # noqa: E402


def run(ticks, rate, domain):
    out = Path(tempfile.mkdtemp(prefix=f'bench-{rate}-'))
    cmd = [sys.executable, '-m', 'uav_dmpc.bringup', str(REPO / 'config' / 'paper.yaml'), '--rate', rate,
           '--ticks', str(ticks), '--out', str(out), '--no-progress', '--domain-id', str(domain)]
    code, stdout, stderr, peaks, total = watch(cmd, REPO)
    peak = peaks.by_name(peaks.rss)
    if code != 0:
        raise SystemExit(f'bringup failed ({code}):\n{stderr}')
    timing = read_timing(out)
    late = sum(n.late_plans for n in read_node_counts(out)[0].values())
    return total, timing.startup_s, timing.span_s, peak, late, stdout


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--ticks', type=int, default=150)
    ap.add_argument('--skip-realtime', action='store_true')
    ap.add_argument('--domain-id', type=int, default=90)
    ns = ap.parse_args()
    progress = Progress()
    progress.update(f'--rate max, {ns.ticks} ticks ...')
    total, startup, ticking, peak, late, stdout = run(ns.ticks, 'max', ns.domain_id)
    progress.end()
    print(f'--rate max, {ns.ticks} ticks: total {total:.2f} s, start-up {startup:.2f} s (processes + discovery), '
          f'tick 0 to tick {ns.ticks} {ticking:.2f} s ({ticking / ns.ticks * 1e3:.1f} ms per tick)')
    print('  ' + next(l for l in stdout.splitlines() if 'solve time' in l).strip())
    print('  peak RSS per process (MiB): ' + ', '.join(f'{k} {v:.0f}' for k, v in sorted(peak.items())))
    print(f'  sum {sum(peak.values()):.0f} MiB over {len(peak)} processes')
    if not ns.skip_realtime:
        progress.update(f'real time, {ns.ticks} ticks ({ns.ticks * 0.2:g} s) ...')
        total, startup, ticking, _, late, _ = run(ns.ticks, 'realtime', ns.domain_id)
        progress.end()
        target = ns.ticks * 0.2
        print(f'realtime, {ns.ticks} ticks: tick 0 to tick {ns.ticks} took {ticking:.3f} s for {target:.1f} s of dt '
              f'({100 * (ticking - target) / target:+.2f} %), start-up {startup:.2f} s, late plans {late}')


if __name__ == '__main__':
    main()
