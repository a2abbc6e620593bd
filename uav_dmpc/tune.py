"""python -m uav_dmpc.tune CONFIG [--low L] [--high H] [--resolution R] [--steps K]

The lambda study of Section 5.3: bisection over the obstacle weight lambda_{i,1} for the
smallest value that keeps E3 = 1 over the whole run, and its trade-off against lambda = 100.
Each probe is a full in-process simulation.
"""
import argparse
import sys
from dataclasses import dataclass

import numpy as np

from .cli import guarded
from .core.config import load_config
from .core.simulator import Simulator

REFERENCE_WEIGHT = 100.0
TRADE_OFF = ('velocity_consistency', 'position_matching', 'communication_equilibrium', 'safety')


@dataclass(frozen=True)
class Probe:
    weight: float
    min_safety: float
    metrics: dict    # name -> (min, mean) over the run

    @property
    def safe(self):
        return self.min_safety >= 1.0


def probe(cfg, weight, ticks=None):
    result = Simulator(cfg.with_overrides(obstacle_weight=weight, ticks=ticks)).run()
    values = list(result.metrics.values())
    stats = {name: (min(getattr(v, name) for v in values), float(np.mean([getattr(v, name) for v in values])))
             for name in TRADE_OFF}
    return Probe(weight, stats['safety'][0], stats)


def bisect(cfg, low, high, resolution, ticks=None, log=print):
    """The smallest safe lambda in [low, high] to ``resolution``, assuming safety is monotone in lambda."""
    probes = {}

    def run(w):
        if w not in probes:
            probes[w] = probe(cfg, w, ticks)
            log(f'  lambda {w:8.3f}: min E3 {probes[w].min_safety:.4f} ({"safe" if probes[w].safe else "unsafe"})')
        return probes[w]

    if not run(high).safe:
        return None, probes
    if run(low).safe:
        return low, probes
    while high - low > resolution:
        mid = 0.5 * (low + high)
        if resolution >= 1:
            mid = float(round(mid))
            if mid in (low, high):
                break
        if run(mid).safe:
            high = mid
        else:
            low = mid
    return high, probes


def parse_args(argv):
    ap = argparse.ArgumentParser(prog='python -m uav_dmpc.tune', description=__doc__.split('\n\n')[1])
    ap.add_argument('config')
    ap.add_argument('--low', type=float, default=0.0, help='lower end of the search (default 0)')
    ap.add_argument('--high', type=float, default=REFERENCE_WEIGHT, help='upper end (default 100)')
    ap.add_argument('--resolution', type=float, default=1.0, help='stop when the bracket is this narrow (default 1)')
    ap.add_argument('--steps', type=int, default=None, help='ticks per probe (default: the config run length)')
    return ap.parse_args(argv)


@guarded('uav_dmpc.tune')
def main(args=None):
    ns = parse_args(sys.argv[1:] if args is None else args)
    if not (0 <= ns.low < ns.high) or ns.resolution <= 0:
        print('uav_dmpc.tune: error: need 0 <= --low < --high and --resolution > 0', file=sys.stderr)
        return 2
    cfg = load_config(ns.config)
    print(f'bisection of lambda in [{ns.low:g}, {ns.high:g}] for E3 = 1 over the run ({cfg.source})')
    best, probes = bisect(cfg, ns.low, ns.high, ns.resolution, ns.steps)
    if best is None:
        print(f'no lambda up to {ns.high:g} keeps E3 = 1; raise --high')
        return 1
    print(f'smallest lambda keeping E3 = 1: {best:g} (resolution {ns.resolution:g})')
    reference = probes.get(REFERENCE_WEIGHT) or probe(cfg, REFERENCE_WEIGHT, ns.steps)
    chosen = probes[best]
    print(f'\ntrade-off, min / mean over the run:  lambda = {best:g}   vs   lambda = {REFERENCE_WEIGHT:g}')
    for name in TRADE_OFF:
        (a_min, a_mean), (b_min, b_mean) = chosen.metrics[name], reference.metrics[name]
        print(f'  {name:28s} {a_min:.4f} / {a_mean:.4f}      {b_min:.4f} / {b_mean:.4f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
