"""python -m uav_dmpc.evaluate BAG --config CONFIG [--odom-topic '/uav{i}/odom'] [--out DIR]

Scores any swarm with the paper's cooperative-capability metrics (E1,1, E1,2, E2, E3 and the
comparison metrics, eqs. 15-24) from a bag of its vehicles' nav_msgs/Odometry, whoever flew
it: another controller, a real flight, this package. CONFIG gives the formation (offsets,
topology, obstacles, safety distances) and the sampling period dt. Writes trajectories.csv,
metrics.csv, config.yaml and the figures into DIR.
"""
# ruff: noqa: D400, D415  (a tool's docstring opens with its usage synopsis, as a man page does)
from __future__ import annotations

import argparse
from pathlib import Path

from ..analysis.evaluation import DEFAULT_PATTERN, evaluate
from ..analysis.figures import plot_all
from ..core.config import load_config
from ..storage.bag import check_bag
from ..storage.runs import ensure_output_dir, new_run_dir, write_run
from ..storage.share import find_config
from .common import say, tool

PROG = 'python -m uav_dmpc.evaluate'


def build(ap: argparse.ArgumentParser) -> None:
    ap.add_argument('bag')
    ap.add_argument('--config', required=True,
                    help='YAML configuration of the formation: a path, or an installed name (paper.yaml, ...)')
    ap.add_argument('--odom-topic', default=DEFAULT_PATTERN, metavar='PATTERN',
                    help="the odometry topic of UAV {i} (default '/uav{i}/odom'); UAV 0 is the tracked one")
    ap.add_argument('--max-gap', type=float, default=1.0, metavar='S',
                    help='a UAV not heard from within S seconds of a sample is absent from it (default 1)')
    ap.add_argument('--out', help='output folder (default runs/<time>-evaluate)')
    ap.add_argument('--no-figures', action='store_true')


@tool(PROG, __doc__, build)
def main(ns: argparse.Namespace) -> int:
    check_bag(ns.bag)
    cfg = load_config(find_config(ns.config))
    out = ensure_output_dir(ns.out) if ns.out else new_run_dir('evaluate')
    run = evaluate(ns.bag, cfg, ns.odom_topic, ns.max_gap)
    write_run(run, out)
    metrics = run.metrics()
    say(f'{ns.bag}: {len(metrics)} samples every {cfg.dt:g} s, {len(cfg.uavs)} tracking UAVs -> '
        f'{out}/trajectories.csv, metrics.csv, config.yaml')
    if metrics:
        last = metrics[-1]
        say(f'  at the end: E1,1 {last.velocity_consistency:.4f}  E1,2 {last.position_matching:.4f}  '
            f'E2 {last.communication_equilibrium:.4f}  E3 {last.safety:.4f}; min E3 '
            f'{min(m.safety for m in metrics):.4f}')
    if not ns.no_figures:
        written = plot_all([run], Path(out))
        say(f'  figures: {", ".join(p.name for p in written)}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
