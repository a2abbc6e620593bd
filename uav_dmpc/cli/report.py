"""python -m uav_dmpc.report SOURCE [SOURCE ...] --out report.html [--labels L ...] [--title T] | DIR/runs.parquet

Writes one self-contained HTML file (plotly, opens offline in any browser) of runs (bags or
run folders, like plot): trajectories in 3D and from above with the obstacles and a time
slider over every UAV and its predicted horizon, the metrics and comparison metrics over time
with the obstacle-avoidance windows shaded, the margins of (14c)-(14f), fallback and late-plan
events, and each run's summary and configuration. Several sources overlay (e.g. lambda 43 vs 100).

Given a campaign's table (runs.parquet, or its folder; --out defaults to DIR/report.html): each
measure against each varied key, the failed runs marked, and the worst run of each measure flown
again into its folder with its own report, linked (--no-worst: none).
"""
# ruff: noqa: D400, D415  (a tool's docstring opens with its usage synopsis, as a man page does)
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..analysis.campaign_report import write_campaign_report
from ..analysis.report import with_plans, write_report
from ..core.errors import InputError
from ..ros.recorded import load_run
from ..storage.campaign import TABLE
from .common import say, tool

PROG = 'python -m uav_dmpc.report'


def build(ap: argparse.ArgumentParser) -> None:
    ap.add_argument('sources', nargs='+', help='bags or run folders (sim --out, bringup --out, export --out)')
    ap.add_argument('--out', default=None, help='the HTML file to write (a campaign\'s: DIR/report.html by default)')
    ap.add_argument('--labels', nargs='+', default=None, help='one legend label per source')
    ap.add_argument('--title', default=None)
    ap.add_argument('--no-worst', action='store_true',
                    help="a campaign's report: no report of each measure's worst run")


def _campaign_table(source: str) -> bool:
    path = Path(source)
    return path.suffix == '.parquet' or (path.is_dir() and (path / TABLE).is_file())


@tool(PROG, __doc__, build)
def main(ns: argparse.Namespace) -> int:
    if any(_campaign_table(s) for s in ns.sources):
        if len(ns.sources) != 1:
            raise InputError("give a campaign's runs.parquet alone (one campaign a report)")
        if ns.out is not None and Path(ns.out).is_dir():
            raise InputError(f'--out {ns.out} is a folder; give the HTML file to write')
        page = write_campaign_report(ns.sources[0], ns.out, worst=not ns.no_worst)
        say(f'{page} ({page.stat().st_size / 1e6:.1f} MB)')
        return 0
    if ns.out is None:
        raise InputError('--out is required: the HTML file to write')
    if ns.labels and len(ns.labels) != len(ns.sources):
        raise InputError('give one --labels entry per source')
    out = Path(ns.out)
    if out.is_dir():
        raise InputError(f'--out {out} is a folder; give the HTML file to write (e.g. {out}/report.html)')
    if not out.parent.is_dir():
        raise InputError(f'--out {out}: the folder {out.parent} does not exist')
    labels = ns.labels or [None] * len(ns.sources)
    # a run folder of bringup holds its bag in OUT/bag: the plans (horizons, late plans) come from there
    runs = [with_plans(load_run(s, label), Path(s) / 'bag') for s, label in zip(ns.sources, labels, strict=True)]
    path = write_report(runs, out, ns.title)
    say(f'{path} ({path.stat().st_size / 1e6:.1f} MB): {", ".join(r.label for r in runs)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
