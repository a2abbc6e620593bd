"""python -m uav_dmpc.command path X,Y,Z ... | formation SHAPE --spacing S [--reassign] | obstacles X,Y,R[,VX,VY] ...

Or: python -m uav_dmpc.command stop | resume.

Commands a flying swarm (core.mission, core.scene) through its leader node, as any ROS 2 node can:
a path for the tracked UAV 0 on /swarm/path (nav_msgs/Path, world frame; one pose is a goal), a
formation on /swarm/formation (uav_dmpc_msgs/Formation), the whole obstacle set on /swarm/obstacles
(uav_dmpc_msgs/ObstacleArray: none given clears it), or the /swarm/stop and /swarm/resume services
(std_srvs/Trigger). It applies from the next tick; the leader refuses a bad command (a pose outside
the height band, a negative radius, ...), counts it and records why. Exit 1 if no run takes it.
[--namespace NS] [--timeout S] go with every command.
"""
# ruff: noqa: D400, D415  (a tool's docstring opens with its usage synopsis, as a man page does)
from __future__ import annotations

import argparse
import math
import sys

from ..core.errors import InputError, RunFailed
from ..core.formation import SHAPES
from ..core.scene import FormationChange, Obstacle
from .common import positive, say, tool

PROG = 'python -m uav_dmpc.command'


def build(ap: argparse.ArgumentParser) -> None:
    sub = ap.add_subparsers(dest='verb', required=True, parser_class=type(ap))
    path = sub.add_parser('path', help="a path for the tracked UAV 0: poses X,Y,Z (m, world frame), flown in order")
    path.add_argument('poses', nargs='+', metavar='X,Y,Z')
    form = sub.add_parser('formation', help='a formation for the tracking UAVs, flown from the next tick')
    form.add_argument('shape', choices=SHAPES)
    form.add_argument('--spacing', type=float, required=True, metavar='M', help='between neighbouring slots (m)')
    form.add_argument('--reassign', action='store_true',
                      help='give the slots out to minimise the total travel (linear assignment)')
    obst = sub.add_parser('obstacles', help='the whole obstacle set: X,Y,R[,VX,VY] each (m, m/s; none: clear it)')
    obst.add_argument('items', nargs='*', metavar='X,Y,R[,VX,VY]')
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


def obstacles(items: list[str]) -> list[Obstacle]:
    out = []
    for n, item in enumerate(items):
        try:
            values = [float(v) for v in item.split(',')]
        except ValueError:
            raise InputError(f'an obstacle is X,Y,R or X,Y,R,VX,VY (numbers), got {item!r}') from None
        if len(values) not in (3, 5) or not all(math.isfinite(v) for v in values):
            raise InputError(f'an obstacle is X,Y,R or X,Y,R,VX,VY (finite numbers), got {item!r}')
        if values[2] < 0:
            raise InputError(f'an obstacle\'s radius must be >= 0 m, got {item!r}')
        vx, vy = (values[3], values[4]) if len(values) == 5 else (0.0, 0.0)
        out.append(Obstacle(n + 1, (values[0], values[1]), (vx, vy), values[2]))
    return out


@tool(PROG, __doc__, build)
def main(ns: argparse.Namespace) -> int:
    positive('--timeout', ns.timeout)
    waypoints = poses(ns.poses) if ns.verb == 'path' else []
    obstacle_set = obstacles(ns.items) if ns.verb == 'obstacles' else []
    if ns.verb == 'formation':
        positive('--spacing', ns.spacing)
    from ..ros.environment import apply_dds_environment
    from ..ros.interface import RESUME_SERVICE, STOP_SERVICE, check_namespace
    namespace = check_namespace(ns.namespace)
    apply_dds_environment()
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from ..ros.commanding import call_trigger, send_formation, send_obstacles, send_path
    from ..ros.swarm_node import shutdown_rclpy

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('uav_dmpc_command', namespace=namespace)
    try:
        if ns.verb == 'path':
            if not send_path(node, waypoints, ns.timeout):
                raise RunFailed(f'no run took {node.resolve_topic_name("swarm/path")} within {ns.timeout:g} s')
            say(f'sent a path of {len(waypoints)} poses to {node.resolve_topic_name("swarm/path")}')
            return 0
        if ns.verb in ('formation', 'obstacles'):
            topic = node.resolve_topic_name(f'swarm/{ns.verb}')
            sent = send_formation(node, FormationChange(ns.shape, ns.spacing, reassign=ns.reassign), ns.timeout) \
                if ns.verb == 'formation' else send_obstacles(node, obstacle_set, ns.timeout)
            if not sent:
                raise RunFailed(f'no run took {topic} within {ns.timeout:g} s')
            say(f'sent a {ns.verb} to {topic}' if ns.verb == 'formation' else
                f'sent {len(obstacle_set)} obstacles to {topic}')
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
