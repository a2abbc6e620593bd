"""python -m uav_dmpc.sim CONFIG [--ticks K] [--lambda L] [--scheme S] [--initial-state ID=X..] [--jobs N] [--out DIR]

Runs Algorithm 1 for the whole swarm (its agents' solves in this process, or spread over N worker
processes: the same run to 0 m) and writes trajectories.csv, metrics.csv and config.yaml in DIR.
Ctrl-C or SIGTERM writes the ticks flown so far, then exits 130 / 143.
"""
# ruff: noqa: D400, D415  (a tool's docstring opens with its usage synopsis, as a man page does)
from __future__ import annotations

import argparse
import sys

from ..core.config import key_table, load_config
from ..core.errors import InputError
from ..core.simulator import Simulator, death_problem
from ..core.summary import format_summary
from ..storage.records import write_record
from ..storage.runs import ensure_output_dir, new_run_dir, write_config
from ..storage.share import find_config
from .common import (
    Progress,
    add_config,
    add_engage,
    add_lambda,
    add_run_length,
    add_scheme,
    add_table,
    initial_states,
    tool,
    uav_values,
)

PROG = 'python -m uav_dmpc.sim'


def build(ap: argparse.ArgumentParser) -> None:
    add_config(ap)
    add_run_length(ap)
    add_lambda(ap)
    add_scheme(ap)
    add_engage(ap)
    ap.add_argument('--out', default=None, help='output folder (default runs/<UTC time>-sim)')
    ap.add_argument('--quiet', action='store_true', help='no progress line')
    ap.add_argument('--jobs', type=int, default=1, metavar='N',
                    help="solve the agents in N worker processes (default 1: this one); the same run, to 0 m")
    ap.add_argument('--drop-rate', type=float, default=0.0, metavar='P',
                    help="testing: every agent loses this fraction of its neighbours' plans, at random, as with "
                         'bringup --drop-rate (real time): extrapolated with eq. (8), a silent link loses it')
    ap.add_argument('--drop-seed', type=int, default=0, metavar='S', help='testing: the seed of --drop-rate')
    ap.add_argument('--inject-crash', action='append', default=[], metavar='UAV:TICK',
                    help="testing: UAV's agent dies at TICK, as with bringup --inject-crash: the others fly on "
                         'without it, as the nodes do')
    add_table(ap, '--list-keys', key_table,
              'print every configuration key (the table of docs/configuration.md) and exit')


@tool(PROG, __doc__, build)
def main(ns: argparse.Namespace) -> int:
    cfg = load_config(find_config(ns.config)).with_overrides(
        obstacle_weight=ns.weight, ticks=ns.ticks, scheme=ns.scheme, constraints=ns.constraints,
        initial_states=initial_states(ns.initial_state))
    deaths = uav_values(ns.inject_crash, '--inject-crash', int)
    for uav, tick in deaths.items():
        problem = death_problem(cfg, uav, tick)
        if problem:
            raise InputError(f'--inject-crash {uav}:{tick}: {problem}')
    if not 0.0 <= ns.drop_rate < 1.0:
        raise InputError(f'--drop-rate must be in [0, 1), got {ns.drop_rate:g}')
    if ns.jobs < 1:
        raise InputError(f'--jobs must be >= 1, got {ns.jobs}')
    out = ensure_output_dir(ns.out) if ns.out else new_run_dir('sim')   # after the checks: a typo leaves no folder
    sim = Simulator(cfg, deaths, ns.drop_rate, ns.drop_seed, ns.jobs)
    progress = Progress(enabled=None if not ns.quiet else False)   # it checks for a swallowed stop signal, too
    try:
        sim.run(on_tick=progress.sim_ticks(cfg.ticks))
    except KeyboardInterrupt:
        progress.end()
        print(f'{PROG}: stopped, writing the ticks flown so far', file=sys.stderr)
        raise
    finally:
        progress.end()
        write_record(sim.partial_record, out)
        write_config(cfg, out)
        print(format_summary(cfg, sim.partial_record, 'simulation', sim.wall_time))
        if sim.link_summary():
            print(f'  links: {sim.link_summary()}')
        print(f'  wrote {out}/trajectories.csv, {out}/metrics.csv, {out}/config.yaml')
    return 0


if __name__ == '__main__':
    sys.exit(main())
