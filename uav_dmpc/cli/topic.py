"""python -m uav_dmpc.topic echo TOPIC [--once] [--field NAME] [--timeout S] | list

`ros2 topic echo` / `ros2 topic list` for machines without ros2cli: prints each message of
TOPIC as the same YAML, '---' after each. The type is found from the ROS graph.
"""
# ruff: noqa: D400, D415  (a tool's docstring opens with its usage synopsis, as a man page does)
from __future__ import annotations

import argparse
import sys

from .common import positive, tool

PROG = 'python -m uav_dmpc.topic'


def build(ap: argparse.ArgumentParser) -> None:
    sub = ap.add_subparsers(dest='verb', required=True, parser_class=type(ap))
    echo = sub.add_parser('echo', help='print the messages of a topic')
    echo.add_argument('topic')
    echo.add_argument('--once', action='store_true', help='print one message and exit')
    echo.add_argument('--field', default=None, help='print only this field (dotted path, e.g. header.stamp)')
    echo.add_argument('--timeout', type=float, default=None,
                      help='give up (exit 1) after S seconds without a publisher or a message')
    sub.add_parser('list', help='list the topics of the graph with their types')


@tool(PROG, __doc__, build)
def main(ns: argparse.Namespace) -> int:
    if getattr(ns, 'timeout', None) is not None:
        positive('--timeout', ns.timeout)
    from ..ros.environment import apply_dds_environment
    apply_dds_environment()
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from ..ros.echo import echo, list_topics
    from ..ros.swarm_node import shutdown_rclpy

    # Python's own handlers stay: Ctrl-C and SIGTERM end the tool through its wrapper (130 / 143)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('uav_dmpc_topic')
    try:
        if ns.verb == 'list':
            list_topics(node)
        else:
            echo(node, ns.topic, once=ns.once, field=ns.field, timeout=ns.timeout)
        return 0
    finally:
        shutdown_rclpy(node)


if __name__ == '__main__':
    sys.exit(main())
