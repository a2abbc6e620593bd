"""python -m uav_dmpc.export BAG --out DIR

Writes trajectories.csv and metrics.csv (the simulator's format) and config.yaml from a
recorded run. The metrics are recomputed from the recorded states; any disagreement
with the recorded /swarm/metrics is reported (exit 1 if beyond --tolerance).
"""
# ruff: noqa: D400, D415  (a tool's docstring opens with its usage synopsis, as a man page does)
from __future__ import annotations

import argparse
import sys

from ..core.errors import RunFailed
from ..ros.recorded import compare_recorded_metrics, load_bag
from ..storage.bag import check_bag
from ..storage.runs import ensure_output_dir, write_run
from .common import tool

PROG = 'python -m uav_dmpc.export'


def build(ap: argparse.ArgumentParser) -> None:
    ap.add_argument('bag')
    ap.add_argument('--out', required=True)
    ap.add_argument('--tolerance', type=float, default=1e-9, help='largest accepted metric difference')


@tool(PROG, __doc__, build)
def main(ns: argparse.Namespace) -> int:
    check_bag(ns.bag)
    ensure_output_dir(ns.out)
    run = load_bag(ns.bag)
    out = write_run(run, ns.out)
    ticks = sorted({r.tick for r in run.trajectories()})
    print(f'{ns.bag}: {len(ticks)} ticks ({ticks[0] if ticks else "-"}..{ticks[-1] if ticks else "-"}), '
          f'{len(run.cfg.uavs)} tracking UAVs -> {out}/trajectories.csv, metrics.csv, config.yaml')
    comparison = compare_recorded_metrics(run, ns.tolerance)
    if comparison.disagreements:
        print('\n'.join(comparison.lines))
        raise RunFailed(f'recomputed metrics disagree with the recorded /swarm/metrics '
                        f'({comparison.disagreements} values, listed above)')
    print(f'recomputed metrics agree with the recorded /swarm/metrics at all {len(run.recorded_metrics)} ticks')
    return 0


if __name__ == '__main__':
    sys.exit(main())
