"""python -m uav_dmpc.command path X,Y,Z [X,Y,Z ...] | stop | resume [--namespace NS] [--timeout S]

Commands a flying swarm (core.mission) through its leader node, as any ROS 2 node can: a path for
the tracked UAV 0 on /swarm/path (nav_msgs/Path, world frame; one pose is a goal), or the
/swarm/stop and /swarm/resume services (std_srvs/Trigger). It applies from the next tick; the
leader refuses a bad path (outside the height band, ...) and counts it. Exit 1 if no run answers.
"""
# ruff: noqa: D400, D415  (a tool's docstring opens with its usage synopsis, as a man page does)
from __future__ import annotations

import argparse
import math
import sys

from ..core.errors import InputError, RunFailed
from .common import positive, say, tool

PROG = 'python -m uav_dmpc.command'


def build(ap: argparse.ArgumentParser) -> None:
    sub = ap.add_subparsers(dest='verb', required=True, parser_class=type(ap))
    path = sub.add_parser('path', help="a path for the tracked UAV 0: poses X,Y,Z (m, world frame), flown in order")
    path.add_argument('poses', nargs='+', metavar='X,Y,Z')
    sub.add_parser('stop', help='UAV 0 brakes to the lowest speed of the band, holding heading and height')
    sub.add_parser('resume', help='UAV 0 takes its path (or its constant velocity) again')
    for p in sub.choices.values():
        p.add_argument('--namespace', default='/', metavar='NS', help="the run's namespace (bringup --namespace)")
        p.add_argument('--timeout', type=float, default=10.0, metavar='S',
                       help='give up (exit 1) when no run takes the command within S seconds (default 10)')


def poses(items: list[str]) -> list[tuple[float, float, float]]:
    out = []
    for item in items:
        try:
            x, y, z = (float(v) for v in item.split(','))
        except ValueError:
            raise InputError(f'a pose is X,Y,Z (three numbers), got {item!r}') from None
        if not all(math.isfinite(v) for v in (x, y, z)):
            raise InputError(f'a pose is three finite numbers, got {item!r}')
        out.append((x, y, z))
    return out


@tool(PROG, __doc__, build)
def main(ns: argparse.Namespace) -> int:
    positive('--timeout', ns.timeout)
    waypoints = poses(ns.poses) if ns.verb == 'path' else []
    from ..ros.environment import apply_dds_environment
    from ..ros.interface import RESUME_SERVICE, STOP_SERVICE, check_namespace
    namespace = check_namespace(ns.namespace)
    apply_dds_environment()
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from ..ros.commanding import call_trigger, send_path
    from ..ros.swarm_node import shutdown_rclpy

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('uav_dmpc_command', namespace=namespace)
    try:
        if ns.verb == 'path':
            if not send_path(node, waypoints, ns.timeout):
                raise RunFailed(f'no run took {node.resolve_topic_name("swarm/path")} within {ns.timeout:g} s')
            say(f'sent a path of {len(waypoints)} poses to {node.resolve_topic_name("swarm/path")}')
            return 0
        service = STOP_SERVICE if ns.verb == 'stop' else RESUME_SERVICE
        answer = call_trigger(node, service, ns.timeout)
        if answer is None:
            raise RunFailed(f'no run answered {node.resolve_service_name(service)} within {ns.timeout:g} s')
        ok, message = answer
        say(message)
        return 0 if ok else 1
    finally:
        shutdown_rclpy(node)


if __name__ == '__main__':
    sys.exit(main())
