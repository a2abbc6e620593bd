"""python -m uav_dmpc.stability CONFIG [--scheme paper|relay] [--strict]

Says whether the configured swarm's DMPC converges: the spectral radius rho of the linearised
closed loop of the synchronous scheme (Algorithm 1), unconstrained, around the formation
(core.stability). rho < 1: formation errors decay by rho per tick; rho > 1: they grow until
the input limits (14e) hold them, in a chatter (the paper's scheme on long chains). It ignores
the obstacles and the constraints (14c)-(14f), which are inactive in formation flight, and
assumes the paper's vehicles (plant: ideal). With --strict the exit code is 1 when unstable.
"""
# ruff: noqa: D400, D415  (a tool's docstring opens with its usage synopsis, as a man page does)
from __future__ import annotations

import argparse

from ..core.config import load_config
from ..core.stability import analyse
from ..storage.share import find_config
from .common import add_config, add_scheme, say, tool

PROG = 'python -m uav_dmpc.stability'


def build(ap: argparse.ArgumentParser) -> None:
    add_config(ap)
    add_scheme(ap)
    ap.add_argument('--strict', action='store_true', help='exit 1 when the loop is unstable')


@tool(PROG, __doc__, build)
def main(ns: argparse.Namespace) -> int:
    cfg = load_config(find_config(ns.config)).with_overrides(scheme=ns.scheme)
    result = analyse(cfg)
    say(f'{ns.config}: {len(cfg.uavs)} UAVs, {len(cfg.graph.edges)} edges, scheme {cfg.scheme}: {result.describe()}')
    if len(cfg.obstacles):
        say(f'  the {len(cfg.obstacles)} obstacles are left out: the analysis is of formation flight, away from them')
    if cfg.plant.model != 'ideal' or cfg.plant.actuator_lag or cfg.plant.disturbance_std:
        say('  the plant section is left out: the analysis assumes the paper\'s vehicles (eq. 1)')
    return 1 if ns.strict and not result.stable else 0


if __name__ == '__main__':
    raise SystemExit(main())
