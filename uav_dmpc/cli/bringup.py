"""python -m uav_dmpc.bringup CONFIG [--rate realtime|max] [--ticks K] [--domain-id N] [--out DIR]

Starts the leader, one agent process per tracking UAV, the metrics node and the recorder,
waits until all have discovered each other (tick 0 is not started before), shows progress,
and stops after the configured run. Ctrl-C / SIGTERM stop every child within 5 s (exit 130 /
143); a child that dies is reported by name and reason, and the others are stopped (exit 1).
"""
# ruff: noqa: D400, D415  (a tool's docstring opens with its usage synopsis, as a man page does)
from __future__ import annotations

import argparse
import signal
import sys

from ..core.errors import EXIT_DEGRADED, RunFailed
from ..core.records import RunTiming
from ..core.summary import format_summary
from ..launch.children import Children
from ..launch.folder import RunFolder
from ..launch.plan import RunPlan, plan_run
from ..launch.supervisor import Supervisor
from ..storage.records import read_record, write_node_counts, write_timing
from .common import add_config, add_engage, add_lambda, add_run_length, add_scheme, tool

PROG = 'python -m uav_dmpc.bringup'


def build(ap: argparse.ArgumentParser) -> None:
    add_config(ap)
    ap.add_argument('--rate', choices=('realtime', 'max'), default='realtime',
                    help='realtime: one tick per dt of wall time (default); max: as fast as the slowest agent')
    add_run_length(ap)
    add_lambda(ap)
    add_scheme(ap)
    add_engage(ap)
    ap.add_argument('--use-sim-time', action='store_true',
                    help='every node takes its time from /clock (ROS time, published by a simulator or a '
                         'replay): the ticks, their stamps and the deadlines follow it')
    ap.add_argument('--domain-id', type=int, default=None, help='ROS_DOMAIN_ID of the run (default: as set)')
    ap.add_argument('--namespace', default='/', metavar='NS',
                    help='ROS namespace of the run: its topics are /NS/uav{i}/..., /NS/swarm/... (default /); '
                         'two runs in one domain need two namespaces')
    ap.add_argument('--out', default=None,
                    help='the run folder: CSVs, config.yaml, params.yaml, logs/ and bag/ '
                         '(default runs/<UTC time>-bringup)')
    ap.add_argument('--log-dir', default=None, help='children logs (default OUT/logs)')
    ap.add_argument('--record', default=None, metavar='DIR',
                    help='record the run to this rosbag2 bag (default OUT/bag)')
    ap.add_argument('--no-record', action='store_true', help='do not record a bag')
    ap.add_argument('--startup-timeout', type=float, default=60.0, metavar='S',
                    help='give up when tick 0 has not started S seconds after launch (default 60)')
    ap.add_argument('--vehicles', choices=('world', 'external'), default='world',
                    help='world (default): a world node flies the vehicles under the config\'s plant model; '
                         'external: they fly themselves and publish /uav{i}/odom (real time only)')
    ap.add_argument('--on-agent-exit', choices=('continue', 'respawn', 'stop'), default='continue',
                    help='continue (default): the swarm flies on without an agent that dies (exit 3, degraded); '
                         'respawn: start it again from its last published plan, it rejoins its neighbours '
                         '(at most 3 times; exit 3); stop: stop the run (exit 1)')
    ap.add_argument('--agents-per-process', type=int, default=1, metavar='N',
                    help='run N agent nodes on one executor per process (ROS 2 composition; default 1, one process '
                         'per UAV): the same topics and results in less memory and start-up')
    ap.add_argument('--compose-nodes', action='store_true',
                    help='run the metrics, world and leader nodes on one executor in one process (ROS 2 '
                         'composition, as --agents-per-process for the agents): the same topics and results, '
                         'fewer messages between processes')
    ap.add_argument('--start-method', choices=('spawn', 'fork'), default='spawn',
                    help='spawn (default): each node process is a new interpreter, python -m MODULE; fork: they are '
                         'forked from one process that imported rclpy and CasADi once, a start about 2x faster but '
                         'not yet reliable (see docs/scale.md)')
    ap.add_argument('--only', default=None, metavar='SELECTION',
                    help='start only these nodes of the run, e.g. uav1-5 or uav6-10,leader,metrics,recorder,world: '
                         'one run over several hosts, each given the same command and --run-id and its own part '
                         '(see README, "Across machines")')
    ap.add_argument('--run-id', default=None, metavar='ID',
                    help="the run's identity (default: drawn at random); every host of one run needs the same")
    ap.add_argument('--foxglove', type=int, nargs='?', const=8765, default=None, metavar='PORT',
                    help='serve the run live to the Foxglove app over its WebSocket protocol (default port 8765; '
                         'open ws://localhost:PORT, and config/foxglove_layout.json for the panels)')
    ap.add_argument('--foxglove-host', default='127.0.0.1', metavar='HOST',
                    help='the address --foxglove serves on (default 127.0.0.1, this machine only; 0.0.0.0: every '
                         'interface, unauthenticated)')
    ap.add_argument('--no-report', action='store_true',
                    help='do not write OUT/report.html (the run\'s interactive report, python -m uav_dmpc.report)')
    ap.add_argument('--no-progress', action='store_true')
    ap.add_argument('--inject-delay', action='append', default=[], metavar='UAV:SECONDS',
                    help='testing: make agent UAV spend SECONDS more in every solve')
    ap.add_argument('--inject-crash', action='append', default=[], metavar='UAV:TICK',
                    help='testing: make agent UAV exit with an error at TICK')
    ap.add_argument('--inject-exit-hang', action='append', default=[], type=int, metavar='UAV',
                    help='testing: make agent UAV hang after its last tick')
    ap.add_argument('--drop-rate', type=float, default=0.0, metavar='P',
                    help='testing: every agent loses this fraction of its neighbours\' plans, at random (real time)')
    ap.add_argument('--drop-seed', type=int, default=0, metavar='S', help='testing: the seed of --drop-rate')


def report(plan: RunPlan, folder: RunFolder, supervisor: Supervisor) -> None:
    """What a finished run prints: start-up and tick times, the summary, where its files are."""
    t = supervisor.timing
    print(f'start-up (processes + discovery) {t.startup():.2f} s, ticks {t.ticking():.2f} s '
          f'with shut-down ({t.leader})')
    if not plan.runs('metrics'):
        print(f'  this host ran {", ".join(c.name for c in supervisor.children.all)}; the run\'s CSVs are written '
              f'on the host that runs metrics')
        return
    out = folder.out
    print(format_summary(plan.cfg, read_record(out, plan.cfg.dt), 'distributed run'))
    dropped = supervisor.dropped()
    print(f'  invalid messages dropped: {"none" if not dropped else f"by {len(dropped)} nodes"}')
    for line in dropped:
        print(f'    {line}')
    degraded = supervisor.degraded()
    if degraded:
        print('  DEGRADED: the swarm flew on without lost UAVs')
        for line in degraded:
            print(f'    {line}')
    print(f'  wrote {out}/trajectories.csv, {out}/metrics.csv, {out}/config.yaml, {out}/nodes.csv')


@tool(PROG, __doc__, build)
def main(ns: argparse.Namespace) -> int:
    plan = plan_run(ns)               # every check first: a bad argument leaves nothing behind
    folder = RunFolder.create(plan)
    supervisor = Supervisor(plan, folder, Children(plan, folder))
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, supervisor.on_signal)
    print(f'uav_dmpc.bringup: {plan.process_count} processes, ticks 0..{plan.cfg.ticks}, rate {ns.rate}, '
          f'ROS_DOMAIN_ID={plan.env.get("ROS_DOMAIN_ID", "0 (default)")}, run id {plan.run_id:#x}, '
          f'logs in {folder.log_dir}', flush=True)
    code = RunFailed.exit_code     # if the run raised: what close() exits with should DDS hang
    try:
        code = supervisor.run()
        if supervisor.reports:     # what the nodes counted, typed, for the benches and for whoever looks
            write_node_counts(*supervisor.node_counts(), folder.out)
            t = supervisor.timing
            leader = supervisor.reports.get('leader')
            write_timing(RunTiming(plan.process_count, t.startup(), t.ticking(),
                                   float(leader.span_seconds) if leader is not None else float('nan')), folder.out)
        if code in (0, EXIT_DEGRADED):
            report(plan, folder, supervisor)
        if folder.bag is not None and (folder.bag / 'metadata.yaml').exists():
            print(f'  bag: {folder.bag}')
        if code in (0, EXIT_DEGRADED) and not ns.no_report and plan.runs('metrics'):
            write_run_report(folder)
    finally:
        supervisor.close(code)   # after the results are written: a hang in DDS loses none of them
    return code


def write_run_report(folder: RunFolder) -> None:
    """OUT/report.html; a run that flew is not failed by its report (a warning says why there is none)."""
    from ..analysis.report import with_plans, write_report
    from ..core.errors import UavDmpcError
    from ..storage.runs import load_folder
    try:
        run = with_plans(load_folder(folder.out, folder.out.name), folder.bag)
        path = write_report([run], folder.out / 'report.html', f'uav_dmpc run {folder.out.name}')
        print(f'  report: {path}')
    except (UavDmpcError, OSError, ImportError) as exc:
        print(f'uav_dmpc.bringup: warning: no report.html ({exc})', file=sys.stderr)


if __name__ == '__main__':
    sys.exit(main())
