"""python -m uav_dmpc.tune CONFIG [--low L] [--high H] [--resolution R] [--ticks K]

The lambda study of Section 5.3: bisection over the obstacle weight lambda_{i,1} for the
smallest value that keeps E3 = 1 over the whole run, and its trade-off against lambda = 100.
Each probe is a full in-process simulation.
"""
# ruff: noqa: D400, D415  (a tool's docstring opens with its usage synopsis, as a man page does)
from __future__ import annotations

import argparse
import sys

from ..core.config import load_config
from ..core.errors import InputError, RunFailed
from ..core.summary import HEADLINE_METRICS
from ..core.tuning import REFERENCE_WEIGHT, bisect, probe
from ..storage.share import find_config
from .common import Progress, add_config, add_run_length, tool

PROG = 'python -m uav_dmpc.tune'


def build(ap: argparse.ArgumentParser) -> None:
    add_config(ap)
    ap.add_argument('--low', type=float, default=0.0, help='lower end of the search (default 0)')
    ap.add_argument('--high', type=float, default=REFERENCE_WEIGHT, help='upper end (default 100)')
    ap.add_argument('--resolution', type=float, default=1.0, help='stop when the bracket is this narrow (default 1)')
    add_run_length(ap, 'each probe flies')


@tool(PROG, __doc__, build)
def main(ns: argparse.Namespace) -> int:
    if not (0 <= ns.low < ns.high) or not ns.resolution > 0:
        raise InputError('need 0 <= --low < --high and --resolution > 0')
    cfg = load_config(find_config(ns.config))
    print(f'bisection of lambda in [{ns.low:g}, {ns.high:g}] for E3 = 1 over the run ({cfg.source})', flush=True)
    progress = Progress()
    try:
        best, probes = bisect(cfg, ns.low, ns.high, ns.resolution, ns.ticks, log=progress.say, progress=progress.ticks)
    finally:
        progress.end()
    if best is None:
        raise RunFailed(f'no lambda up to {ns.high:g} keeps E3 = 1; raise --high')
    print(f'smallest lambda keeping E3 = 1: {best:g} (resolution {ns.resolution:g})')
    reference = probes.get(REFERENCE_WEIGHT) or probe(cfg, REFERENCE_WEIGHT, ns.ticks)
    chosen = probes[best]
    print(f'\ntrade-off, min / mean over the run:  lambda = {best:g}   vs   lambda = {REFERENCE_WEIGHT:g}')
    for name in HEADLINE_METRICS:
        (a_min, a_mean), (b_min, b_mean) = chosen.metrics[name], reference.metrics[name]
        print(f'  {name:28s} {a_min:.4f} / {a_mean:.4f}      {b_min:.4f} / {b_mean:.4f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
