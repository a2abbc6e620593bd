"""python -m uav_dmpc.reproduce [--out docs] [--skip-distributed]

Regenerates docs/reproduction.md and docs/figures/: Sections 5.1, 5.2 and 5.3 of Drones 2025,
9, 366, each claim of the paper beside the value measured here, plus one distributed run
compared with the in-process simulator.
"""
# ruff: noqa: D400, D415  (a tool's docstring opens with its usage synopsis, as a man page does)
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..analysis.reproduction import REPO, write_report
from ..storage.runs import ensure_output_dir
from .common import Progress, tool

PROG = 'python -m uav_dmpc.reproduce'


def build(ap: argparse.ArgumentParser) -> None:
    ap.add_argument('--out', default=str(REPO / 'docs'), help='where reproduction.md and figures/ go (default docs/)')
    ap.add_argument('--skip-distributed', action='store_true', help='no bringup run against the simulator')


@tool(PROG, __doc__, build)
def main(ns: argparse.Namespace) -> int:
    out = ensure_output_dir(Path(ns.out))
    progress = Progress()
    try:
        path = write_report(out, ns.skip_distributed, log=progress.say, progress=progress.ticks)
    finally:
        progress.end()
    print(f'wrote {path} and {len(list((out / "figures").glob("*.png")))} figures')
    return 0


if __name__ == '__main__':
    sys.exit(main())
