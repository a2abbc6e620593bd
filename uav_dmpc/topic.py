"""python -m uav_dmpc.topic echo TOPIC [--once] [--field NAME] [--timeout S]

`ros2 topic echo` for machines without ros2cli: prints each message of TOPIC as the
same YAML, '---' between messages. The type is found from the ROS graph.
"""
import argparse
import importlib
import sys
import time

from .cli import guarded
from .ros.environment import apply_dds_environment


def message_class(type_name):
    """'uav_dmpc_msgs/msg/SwarmMetrics' -> the class."""
    pkg, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


def pick(data, field):
    for part in field.split('.'):
        if not isinstance(data, dict) or part not in data:
            raise KeyError(field)
        data = data[part]
    return data


def parse_args(argv):
    ap = argparse.ArgumentParser(prog='python -m uav_dmpc.topic', description=__doc__.split('\n\n')[1])
    sub = ap.add_subparsers(dest='verb', required=True)
    echo = sub.add_parser('echo', help='print the messages of a topic')
    echo.add_argument('topic')
    echo.add_argument('--once', action='store_true', help='print one message and exit')
    echo.add_argument('--field', default=None, help='print only this field (dotted path, e.g. header.stamp)')
    echo.add_argument('--timeout', type=float, default=None, help='give up after S seconds without a message')
    sub.add_parser('list', help='list the topics of the graph with their types')
    return ap.parse_args(argv)


@guarded('uav_dmpc.topic')
def main(args=None):
    ns = parse_args(sys.argv[1:] if args is None else args)
    apply_dds_environment()
    import rclpy
    from rclpy.executors import ExternalShutdownException
    import yaml

    from .ros.introspection import _EchoDumper, message_to_dict, message_to_yaml
    from .ros.qos import TICK_QOS
    from .ros.swarm_node import shutdown_rclpy

    rclpy.init()
    node = rclpy.create_node('uav_dmpc_topic')
    try:
        start = time.monotonic()
        if ns.verb == 'list':
            time.sleep(0.5)
            rclpy.spin_once(node, timeout_sec=0.5)
            for name, types in sorted(node.get_topic_names_and_types()):
                print(f'{name} [{", ".join(types)}]')
            return 0
        types = []
        while not types:
            types = dict(node.get_topic_names_and_types()).get(ns.topic, [])
            if types:
                break
            if ns.timeout is not None and time.monotonic() - start > ns.timeout:
                print(f'uav_dmpc.topic: no publisher of {ns.topic} within {ns.timeout:g} s', file=sys.stderr)
                return 1
            rclpy.spin_once(node, timeout_sec=0.1)
        cls = message_class(types[0])
        done = []

        def on_msg(msg):
            if ns.field:
                try:
                    value = pick(message_to_dict(msg), ns.field)
                except KeyError:
                    print(f'uav_dmpc.topic: {cls.__name__} has no field {ns.field}', file=sys.stderr)
                    done.append(2)
                    return
                text = yaml.dump(value, Dumper=_EchoDumper, default_flow_style=False, sort_keys=False)
                if text.endswith('\n...\n'):
                    text = text[:-4]
            else:
                text = message_to_yaml(msg)
            sys.stdout.write(text + '---\n')
            sys.stdout.flush()
            if ns.once:
                done.append(0)

        node.create_subscription(cls, ns.topic, on_msg, TICK_QOS)
        last = time.monotonic()
        while not done:
            rclpy.spin_once(node, timeout_sec=0.1)
            if ns.timeout is not None and time.monotonic() - last > ns.timeout:
                print(f'uav_dmpc.topic: no message on {ns.topic} within {ns.timeout:g} s', file=sys.stderr)
                return 1
        return done[0]
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        shutdown_rclpy(node)


if __name__ == '__main__':
    sys.exit(main())
