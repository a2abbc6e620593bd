"""python -m uav_dmpc.campaign FILE --out DIR [--workers N] [--scheduler ADDRESS] [--retry-failed] [--list]

Expands a campaign file (config/campaigns/*.yaml, docs/campaigns.md) into fully resolved runs and
flies them on Dask: a local cluster of N worker processes (default: one per core), or the running
scheduler at ADDRESS (tcp://host:8786, its workers on any hosts). Writes DIR/runs/<key>/config.yaml
(re-flyable with sim) and metrics.parquet per run, and DIR/runs.parquet, one row per run. A run
already in DIR is not flown again: the same command after a crash or Ctrl-C finishes the rest.
"""
# ruff: noqa: D400, D415  (a tool's docstring opens with its usage synopsis, as a man page does)
from __future__ import annotations

import argparse
import os
import shutil
import sys

from ..core.campaign import expand, load_campaign, measure_table
from ..core.errors import InputError, RunFailed
from ..launch.campaign import Tally, run_campaign
from ..storage.campaign import TABLE
from ..storage.runs import ensure_output_dir
from ..storage.share import find_config
from .common import Progress, add_table, tool

PROG = 'python -m uav_dmpc.campaign'
CAMPAIGN_COPY = 'campaign.yaml'


def build(ap: argparse.ArgumentParser) -> None:
    ap.add_argument('campaign', metavar='FILE', help='the campaign file (config/campaigns/*.yaml)')
    add_table(ap, '--list-measures', measure_table,
              'print every measure a campaign can collect (the table of docs/campaigns.md) and exit')
    ap.add_argument('--out', metavar='DIR', help='the campaign folder (made; reused to resume)')
    ap.add_argument('--workers', type=int, default=os.cpu_count() or 1, metavar='N',
                    help='worker processes of the local Dask cluster (default: one per core)')
    ap.add_argument('--scheduler', metavar='ADDRESS', help='a running Dask scheduler (tcp://host:8786) instead')
    ap.add_argument('--retry-failed', action='store_true', help='fly again the runs recorded as failed')
    ap.add_argument('--list', action='store_true', help='print the runs (key and values) and exit, flying nothing')
    ap.add_argument('--quiet', action='store_true', help='no progress line')


@tool(PROG, __doc__, build)
def main(ns: argparse.Namespace) -> int:
    if ns.workers < 1:
        raise InputError(f'--workers must be >= 1, got {ns.workers}')
    if ns.out is None and not ns.list:
        raise InputError('--out DIR is required: the campaign folder')
    c = load_campaign(ns.campaign, find_config)
    runs = expand(c)
    invalid = [r for r in runs if r.problem]
    if ns.list:
        for spec in runs:
            values = ' '.join(f'{k}={v}' for k, v in spec.values.items())
            print(spec.key, values, f'INVALID: {spec.problem}' if spec.problem else '')
        return 0
    out = ensure_output_dir(ns.out)
    shutil.copyfile(c.source, out / CAMPAIGN_COPY)
    print(f'campaign {c.source}: {len(runs)} runs ({len(invalid)} invalid draws) of {c.base}, '
          f'measures {", ".join(c.measures)}', flush=True)
    progress = Progress(enabled=None if not ns.quiet else False)
    shown = [-1]

    def on_progress(t: Tally) -> None:
        bar = int(30 * (t.done + t.skipped) / max(1, t.total))
        progress.update(f'[{"#" * bar}{"." * (30 - bar)}] {t.line()}')
        tenth = 10 * (t.done + t.skipped) // max(1, t.total)
        if not progress.live and not ns.quiet and tenth > shown[0]:   # a log (CI) gets a line a tenth
            print(t.line(), flush=True)
            shown[0] = tenth

    where = ns.scheduler or f'a local cluster of {ns.workers} workers'
    try:
        rows = run_campaign(c, runs, out, workers=ns.workers, scheduler=ns.scheduler,
                            retry_failed=ns.retry_failed, on_progress=on_progress)
    except KeyboardInterrupt:
        progress.end()
        print(f'{PROG}: stopped; the runs that finished are in {out / TABLE}; the same command flies the rest',
              file=sys.stderr)
        raise
    finally:
        progress.end()
    bad = [r for r in rows if r['status'] != 'ok']
    print(f'{len(rows)} runs on {where}: {len(rows) - len(bad)} ok, {len(bad)} failed or invalid; wrote {out / TABLE}')
    for r in bad[:10]:
        print(f'  {r["key"]} {r["status"]}: {r["error"]}')
    if len(bad) > 10:
        print(f'  ... and {len(bad) - 10} more (the status and error columns of the table)')
    if bad and len(bad) == len(rows):
        raise RunFailed('every run failed')
    return 0


if __name__ == '__main__':
    sys.exit(main())
