"""python -m uav_dmpc.replay BAG [--rate X] [--loop] [--topics T ...] [--wait-for-subscribers S]

Republishes a bag's messages with their recorded timing, as the serialized bytes that
were recorded (nothing re-encoded), so `python -m uav_dmpc.topic echo`, RViz or any
subscriber sees the run again. /swarm/config and /swarm/status are published latched.
"""
from __future__ import annotations

import argparse
import sys

from .cli import positive, tool
from .core.errors import BagError
from .storage.bag import read_bag

PROG = 'python -m uav_dmpc.replay'


def build(ap: argparse.ArgumentParser) -> None:
    ap.add_argument('bag')
    ap.add_argument('--rate', type=float, default=1.0, help='playback speed factor (default 1)')
    ap.add_argument('--loop', action='store_true', help='start again at the end (Ctrl-C stops)')
    ap.add_argument('--topics', nargs='+', default=None, help='only these topics')
    ap.add_argument('--wait-for-subscribers', type=float, default=1.0, metavar='S',
                    help='wait up to S seconds for every topic to have a subscriber before playing (default 1)')


@tool(PROG, __doc__, build)
def main(ns: argparse.Namespace) -> int:
    positive('--rate', ns.rate)
    messages = list(read_bag(ns.bag, set(ns.topics) if ns.topics else None))
    if not messages:
        raise BagError(f'no messages{" on " + " ".join(ns.topics) if ns.topics else ""} in {ns.bag}')
    from .ros.environment import apply_dds_environment
    apply_dds_environment()
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from .ros.playback import flush, play, publishers, wait_for_subscribers
    from .ros.swarm_node import shutdown_rclpy

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('uav_dmpc_replay')
    try:
        pubs = publishers(node, messages)
        wait_for_subscribers(node, pubs, ns.wait_for_subscribers)
        count = play(pubs, messages, ns.rate)
        while ns.loop:
            count += play(pubs, messages, ns.rate)
        flush(pubs)
        print(f'replayed {count} messages on {len(pubs)} topics from {ns.bag}')
        return 0
    finally:
        shutdown_rclpy(node)


if __name__ == '__main__':
    sys.exit(main())
