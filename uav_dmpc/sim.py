"""python -m uav_dmpc.sim CONFIG [--steps K] [--lambda L] [--out DIR]

Runs Algorithm 1 for the whole swarm in this one process and writes trajectories.csv
and metrics.csv in DIR. Ctrl-C writes the ticks flown so far, then exits 130.
"""
import argparse
import sys
from pathlib import Path

from .cli import default_run_dir, guarded
from .core.config import load_config
from .core.parameters import config_text
from .core.simulator import Simulator
from .summary import format_summary


def parse_args(argv):
    ap = argparse.ArgumentParser(prog='python -m uav_dmpc.sim', description=__doc__.split('\n\n')[1])
    ap.add_argument('config', help='YAML configuration (e.g. config/paper.yaml)')
    ap.add_argument('--steps', type=int, default=None, help='fly ticks 0..K (default: the config run length)')
    ap.add_argument('--lambda', dest='weight', type=float, default=None, help='obstacle weight lambda_{i,1}')
    ap.add_argument('--out', default=None, help='output folder (default runs/<UTC time>-sim)')
    ap.add_argument('--quiet', action='store_true', help='no progress line')
    return ap.parse_args(argv)


@guarded('uav_dmpc.sim')
def main(args=None):
    ns = parse_args(sys.argv[1:] if args is None else args)
    cfg = load_config(ns.config).with_overrides(obstacle_weight=ns.weight, ticks=ns.steps)
    out = ns.out or default_run_dir('sim')
    sim = Simulator(cfg)
    progress = None
    if not ns.quiet and sys.stderr.isatty():
        def progress(k, plans, value):
            print(f'\rtick {k}/{cfg.ticks}  E1,1 {value.velocity_consistency:.3f}  '
                  f'E1,2 {value.position_matching:.3f}  E2 {value.communication_equilibrium:.3f}  '
                  f'E3 {value.safety:.3f}', end='', file=sys.stderr, flush=True)
    try:
        result = sim.run(on_tick=progress)
        record, code = result.record, 0
    except KeyboardInterrupt:
        record, code = sim.partial_record, 130
        print('\nuav_dmpc.sim: interrupted, writing the ticks flown so far', file=sys.stderr)
    if progress:
        print(file=sys.stderr)
    record.write(out)
    Path(out, 'config.yaml').write_text(config_text(cfg))
    print(format_summary(cfg, record, 'simulation', getattr(sim, 'wall_time', None)))
    print(f'  wrote {out}/trajectories.csv, {out}/metrics.csv, {out}/config.yaml')
    return code


if __name__ == '__main__':
    sys.exit(main())
