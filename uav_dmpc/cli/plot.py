"""python -m uav_dmpc.plot SOURCE [SOURCE ...] --out DIR [--labels L ...]

PNG figures of runs (bags or run folders), as in the paper: 3D and 2D trajectories, speeds
with their bounds, the four metrics over time and the paper's metrics against the comparison
metrics. Several sources overlay their metrics; trajectories and speeds get one file each.
"""
# ruff: noqa: D400, D415  (a tool's docstring opens with its usage synopsis, as a man page does)
from __future__ import annotations

import argparse
import sys

from ..analysis.figures import plot_all
from ..core.errors import InputError
from ..ros.recorded import load_run
from ..storage.runs import ensure_output_dir
from .common import tool

PROG = 'python -m uav_dmpc.plot'


def build(ap: argparse.ArgumentParser) -> None:
    ap.add_argument('sources', nargs='+', help='bags or run folders (sim --out, bringup --out, export --out)')
    ap.add_argument('--out', required=True)
    ap.add_argument('--labels', nargs='+', default=None, help='one legend label per source')


@tool(PROG, __doc__, build)
def main(ns: argparse.Namespace) -> int:
    if ns.labels and len(ns.labels) != len(ns.sources):
        raise InputError('give one --labels entry per source')
    labels = ns.labels or [None] * len(ns.sources)
    runs = [load_run(s, label) for s, label in zip(ns.sources, labels, strict=True)]
    ensure_output_dir(ns.out)
    for path in plot_all(runs, ns.out):
        print(path)
    return 0


if __name__ == '__main__':
    sys.exit(main())
