"""python -m uav_dmpc.tune (CONFIG | --campaign FILE --out DIR) [--low L] [--high H] [--resolution R] [--ticks K]

The lambda study of Section 5.3: bisection over the obstacle weight lambda_{i,1} for the
smallest value that keeps E3 = 1 over the whole run, and its trade-off against lambda = 100.
Each probe is a full in-process simulation. With --campaign (and --workers N or --scheduler
ADDRESS), each probe flies every run of the campaign at that lambda on Dask (its obstacle fields,
seeds, ...), and lambda is safe when E3 = 1 in all of them. The runs go to DIR, keyed by
configuration: started again, tune reuses them.
"""
# ruff: noqa: D400, D415  (a tool's docstring opens with its usage synopsis, as a man page does)
from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable

from ..core.campaign import load_campaign
from ..core.config import load_config
from ..core.errors import InputError, RunFailed
from ..core.summary import HEADLINE_METRICS
from ..core.tuning import REFERENCE_WEIGHT, Probe, bisect, bisect_probes, probe
from ..launch.campaign import Tally, campaign_probe, check_tunable, close_client, open_client
from ..storage.runs import ensure_output_dir
from ..storage.share import find_config
from .common import Progress, add_run_length, tool

PROG = 'python -m uav_dmpc.tune'


def build(ap: argparse.ArgumentParser) -> None:
    ap.add_argument('config', nargs='?', help='YAML configuration: a path, or a name of the installed configurations '
                                              '(paper.yaml, scenarios/scenario2.yaml, ...); or give --campaign')
    ap.add_argument('--low', type=float, default=0.0, help='lower end of the search (default 0)')
    ap.add_argument('--high', type=float, default=REFERENCE_WEIGHT, help='upper end (default 100)')
    ap.add_argument('--resolution', type=float, default=1.0, help='stop when the bracket is this narrow (default 1)')
    add_run_length(ap, 'each probe flies')
    ap.add_argument('--campaign', metavar='FILE', help='search over every run of this campaign (safe: E3 = 1 in all)')
    ap.add_argument('--out', metavar='DIR', help="--campaign: the folder of the probes' runs (reused to resume)")
    ap.add_argument('--workers', type=int, default=os.cpu_count() or 1, metavar='N',
                    help='--campaign: worker processes of the local Dask cluster (default: one per core)')
    ap.add_argument('--scheduler', metavar='ADDRESS', help='--campaign: a running Dask scheduler instead')


@tool(PROG, __doc__, build)
def main(ns: argparse.Namespace) -> int:
    if not (0 <= ns.low < ns.high) or not ns.resolution > 0:
        raise InputError('need 0 <= --low < --high and --resolution > 0')
    if (ns.config is None) == (ns.campaign is None):
        raise InputError('give a CONFIG or --campaign FILE (one of them)')
    if ns.campaign and (ns.out is None or ns.ticks is not None):
        raise InputError('--campaign needs --out DIR (and the run length is the campaign file\'s ticks:)')
    if ns.workers < 1:
        raise InputError(f'--workers must be >= 1, got {ns.workers}')
    progress = Progress()
    if ns.campaign:
        c = load_campaign(ns.campaign, find_config)
        check_tunable(c)
        out = ensure_output_dir(ns.out)
        print(f'bisection of lambda in [{ns.low:g}, {ns.high:g}] for E3 = 1 over every run of {c.source}', flush=True)
        client = open_client(ns.workers, ns.scheduler)
        try:
            at = campaign_probe(c, out, client, on_progress=lambda t: progress.update(_line(t)))
            return _search(ns, at, progress, 'every run of the campaign, the lowest minimum / the mean of means')
        finally:
            progress.end()
            close_client(client)
    cfg = load_config(find_config(ns.config))
    print(f'bisection of lambda in [{ns.low:g}, {ns.high:g}] for E3 = 1 over the run ({cfg.source})', flush=True)
    try:
        best, probes = bisect(cfg, ns.low, ns.high, ns.resolution, ns.ticks, log=progress.say, progress=progress.ticks)
    finally:
        progress.end()
    return _report(ns, best, probes, lambda w: probe(cfg, w, ns.ticks), 'min / mean over the run')


def _line(t: Tally) -> str:
    return f'probe: {t.line()}'


def _search(ns: argparse.Namespace, at: Callable[[float], Probe], progress: Progress, what: str) -> int:
    best, probes = bisect_probes(at, ns.low, ns.high, ns.resolution, log=progress.say)
    progress.end()
    return _report(ns, best, probes, at, what)


def _report(ns: argparse.Namespace, best: float | None, probes: dict[float, Probe],
            at: Callable[[float], Probe], what: str) -> int:
    if best is None:
        raise RunFailed(f'no lambda up to {ns.high:g} keeps E3 = 1; raise --high')
    print(f'smallest lambda keeping E3 = 1: {best:g} (resolution {ns.resolution:g})')
    reference = probes.get(REFERENCE_WEIGHT) or at(REFERENCE_WEIGHT)
    chosen = probes[best]
    print(f'\ntrade-off, {what}:  lambda = {best:g}   vs   lambda = {REFERENCE_WEIGHT:g}')
    for name in HEADLINE_METRICS:
        (a_min, a_mean), (b_min, b_mean) = chosen.metrics[name], reference.metrics[name]
        print(f'  {name:28s} {a_min:.4f} / {a_mean:.4f}      {b_min:.4f} / {b_mean:.4f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
