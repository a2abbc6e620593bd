"""python -m uav_dmpc.replay BAG [--rate X] [--loop] [--topics T ...] [--wait-for-subscribers S]

Republishes a bag's messages with their recorded timing, as the serialized bytes that
were recorded (nothing re-encoded), so `python -m uav_dmpc.topic echo`, RViz or any
subscriber sees the run again. /swarm/config is published latched.
"""
import argparse
import sys
import time

from .cli import guarded


def parse_args(argv):
    ap = argparse.ArgumentParser(prog='python -m uav_dmpc.replay', description=__doc__.split('\n\n')[1])
    ap.add_argument('bag')
    ap.add_argument('--rate', type=float, default=1.0, help='playback speed factor (default 1)')
    ap.add_argument('--loop', action='store_true', help='start again at the end (Ctrl-C stops)')
    ap.add_argument('--topics', nargs='+', default=None, help='only these topics')
    ap.add_argument('--wait-for-subscribers', type=float, default=1.0, metavar='S',
                    help='wait up to S seconds for every topic to have a subscriber before playing (default 1)')
    return ap.parse_args(argv)


@guarded('uav_dmpc.replay')
def main(args=None):
    ns = parse_args(sys.argv[1:] if args is None else args)
    if ns.rate <= 0:
        print('uav_dmpc.replay: error: --rate must be > 0', file=sys.stderr)
        return 2
    from .bag import read_bag
    from .runs import is_bag
    if not is_bag(ns.bag):
        print(f'uav_dmpc.replay: error: {ns.bag} is not a rosbag2 bag (no metadata.yaml)', file=sys.stderr)
        return 2
    messages = list(read_bag(ns.bag, set(ns.topics) if ns.topics else None))
    if not messages:
        print(f'uav_dmpc.replay: error: no messages{" on " + " ".join(ns.topics) if ns.topics else ""} in {ns.bag}',
              file=sys.stderr)
        return 2

    from .ros.environment import apply_dds_environment
    apply_dds_environment()
    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import ExternalShutdownException

    from .ros import topics as names
    from .ros.qos import LATCHED_QOS, STATUS_QOS, TICK_QOS
    from .ros.swarm_node import shutdown_rclpy
    from .topic import message_class

    rclpy.init()
    node = rclpy.create_node('uav_dmpc_replay')
    try:
        pubs = {}
        for topic, msgtype, _, _ in messages:
            if topic not in pubs:
                qos = LATCHED_QOS if topic == names.CONFIG else STATUS_QOS if topic == names.STATUS else TICK_QOS
                pubs[topic] = node.create_publisher(message_class(msgtype), topic, qos)
        end = time.monotonic() + ns.wait_for_subscribers
        while time.monotonic() < end and not all(p.get_subscription_count() for p in pubs.values()):
            rclpy.spin_once(node, timeout_sec=0.02)
        first = messages[0][2]
        count = 0
        while True:
            start = time.monotonic()
            for topic, _, stamp, raw in messages:
                due = start + (stamp - first) / 1e9 / ns.rate
                while (delay := due - time.monotonic()) > 0:
                    time.sleep(min(delay, 0.05))
                pubs[topic].publish(bytes(raw))   # the recorded CDR bytes
                count += 1
            if not ns.loop:
                break
        for p in pubs.values():
            p.wait_for_all_acked(Duration(seconds=3))
        print(f'replayed {count} messages on {len(pubs)} topics from {ns.bag}')
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    finally:
        shutdown_rclpy(node)


if __name__ == '__main__':
    sys.exit(main())
