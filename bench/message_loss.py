"""Scenario 1 in real time with plans lost on the links between UAVs (issue: lossy links).

Each agent loses, at random (seeded), a fraction P of its neighbours' plans (bringup --drop-rate P)
and flies the eq. (8) extrapolation of the last plan it has instead. For P = 0, 0.1, 0.3 prints the
min distances, whether (14c)-(14f) hold, min E3, E1,2 at 40 s, the late plans and plans lost, and
the UAVs lost / rejoined (a link silent for run.neighbour_timeout).

    python bench/message_loss.py [--ticks 200] [--rates 0 0.1 0.3] [--seed 1]
"""
import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from uav_dmpc.cli.common import Progress  # noqa: E402
from uav_dmpc.core.checks import check_rows  # noqa: E402
from uav_dmpc.core.config import load_config  # noqa: E402
from uav_dmpc.storage.records import read_csv, read_node_counts, read_record  # noqa: E402


def run(rate, ticks, seed, domain, out):
    cmd = [sys.executable, '-m', 'uav_dmpc.bringup', 'paper.yaml', '--ticks', str(ticks), '--drop-rate', str(rate),
           '--drop-seed', str(seed), '--no-progress', '--no-record', '--out', str(out), '--domain-id', str(domain)]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=3600)
    if proc.returncode not in (0, 3):
        raise SystemExit(f'bringup failed ({proc.returncode}):\n{proc.stderr}')
    cfg = load_config(REPO / 'config' / 'paper.yaml')
    report = check_rows(cfg, read_record(out, cfg.dt).trajectories)
    metrics = read_csv(out / 'metrics.csv')
    nodes = read_node_counts(out)[0].values()
    late = sum(n.late_plans for n in nodes)
    lost = sum(n.injected_drops for n in nodes)
    events = read_csv(out / 'events.csv')
    return (f'P = {rate:<4g} exit {proc.returncode}: (14c)-(14f) {"hold" if report.ok() else "VIOLATED"}, '
            f'min inter-UAV {report.min_inter_uav:.2f} m, min obstacle {report.min_obstacle:.2f} m, '
            f'min E3 {min(m["safety"] for m in metrics):.4f}, E1,2 at {metrics[-1]["t"]:g} s '
            f'{metrics[-1]["position_matching"]:.4f}, late plans {late}, plans lost {lost}, '
            f'events {[(e["tick"], e["uav"], e["event"]) for e in events]}')


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--ticks', type=int, default=200)
    ap.add_argument('--rates', type=float, nargs='+', default=[0.0, 0.1, 0.3])
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--domain-id', type=int, default=84)
    ns = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        progress = Progress()
        for n, rate in enumerate(ns.rates):
            progress.update(f'run {n + 1}/{len(ns.rates)}: {rate:.0%} of the plans lost, {ns.ticks} ticks ...')
            line = run(rate, ns.ticks, ns.seed, ns.domain_id + n, Path(tmp) / f'p{n}')
            progress.end()
            print(line, flush=True)


if __name__ == '__main__':
    main()
