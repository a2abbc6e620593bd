"""python -m uav_dmpc.export BAG --out DIR

Writes trajectories.csv and metrics.csv (the simulator's format) and config.yaml from a
recorded run. The metrics are recomputed from the recorded states; any disagreement
with the recorded /swarm/metrics is reported (exit 1 if beyond --tolerance).
"""
import argparse
import sys

from .cli import guarded
from .core.metrics import MetricsValue
from .runs import RunError, load_bag, write_run


def compare(run, tolerance):
    """Lines describing where recomputed and recorded metrics differ, and their count."""
    recomputed = {r['tick']: r for r in run.metrics()}
    lines, bad = [], 0
    missing = sorted(set(recomputed) ^ set(run.recorded_metrics))
    if missing:
        lines.append(f'  ticks in only one of recorded / recomputed: {missing[:10]}{" ..." if len(missing) > 10 else ""}')
        bad += len(missing)
    for name in MetricsValue.FIELDS:
        diffs = [abs(recomputed[t][name] - getattr(v, name)) for t, v in run.recorded_metrics.items()
                 if t in recomputed and recomputed[t][name] != getattr(v, name)]
        worst = max(diffs, default=0.0)
        if worst > tolerance:
            bad += sum(d > tolerance for d in diffs)
            lines.append(f'  {name}: differs by up to {worst:.3g} at {sum(d > tolerance for d in diffs)} ticks')
    return lines, bad


@guarded('uav_dmpc.export')
def main(args=None):
    ap = argparse.ArgumentParser(prog='python -m uav_dmpc.export', description=__doc__.split('\n\n')[1])
    ap.add_argument('bag')
    ap.add_argument('--out', required=True)
    ap.add_argument('--tolerance', type=float, default=1e-9, help='largest accepted metric difference')
    ns = ap.parse_args(sys.argv[1:] if args is None else args)
    try:
        run = load_bag(ns.bag)
    except (RunError, FileNotFoundError) as exc:
        print(f'uav_dmpc.export: error: {exc}', file=sys.stderr)
        return 2
    except Exception as exc:   # noqa: BLE001 - a damaged bag: say which and why, no traceback
        print(f'uav_dmpc.export: error: cannot read {ns.bag}: {exc}', file=sys.stderr)
        return 2
    out = write_run(run, ns.out)
    ticks = sorted({r['tick'] for r in run.trajectories()})
    print(f'{ns.bag}: {len(ticks)} ticks ({ticks[0] if ticks else "-"}..{ticks[-1] if ticks else "-"}), '
          f'{len(run.cfg.uavs)} tracking UAVs -> {out}/trajectories.csv, metrics.csv, config.yaml')
    lines, bad = compare(run, ns.tolerance)
    if bad:
        print(f'recomputed metrics disagree with the recorded /swarm/metrics ({bad} values):')
        print('\n'.join(lines))
        return 1
    print(f'recomputed metrics agree with the recorded /swarm/metrics at all {len(run.recorded_metrics)} ticks')
    return 0


if __name__ == '__main__':
    sys.exit(main())
