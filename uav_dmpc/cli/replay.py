"""python -m uav_dmpc.replay BAG [--rate X] [--loop] [--topics T ...] [--foxglove [PORT]]

Republishes a bag's messages with their recorded timing, as the serialized bytes that
were recorded (nothing re-encoded), so `python -m uav_dmpc.topic echo`, RViz or any
subscriber sees the run again. /swarm/config and /swarm/status are published latched.
With --foxglove the same messages are served to the Foxglove app, as bringup --foxglove does live.
"""
# ruff: noqa: D400, D415  (a tool's docstring opens with its usage synopsis, as a man page does)
from __future__ import annotations

import argparse
import sys
import time

from ..core.errors import BagError
from ..storage.bag import read_bag
from .common import positive, tool

PROG = 'python -m uav_dmpc.replay'


def build(ap: argparse.ArgumentParser) -> None:
    ap.add_argument('bag')
    ap.add_argument('--rate', type=float, default=1.0, help='playback speed factor (default 1)')
    ap.add_argument('--loop', action='store_true', help='start again at the end (Ctrl-C stops)')
    ap.add_argument('--topics', nargs='+', default=None, help='only these topics')
    ap.add_argument('--wait-for-subscribers', type=float, default=1.0, metavar='S',
                    help='wait up to S seconds for every topic to have a subscriber before playing (default 1)')
    ap.add_argument('--foxglove', type=int, nargs='?', const=8765, default=None, metavar='PORT',
                    help='also serve the replay to the Foxglove app over its WebSocket protocol (default port 8765)')
    ap.add_argument('--foxglove-host', default='127.0.0.1', metavar='HOST',
                    help='the address --foxglove serves on (default 127.0.0.1, this machine only)')


@tool(PROG, __doc__, build)
def main(ns: argparse.Namespace) -> int:
    positive('--rate', ns.rate)
    messages = list(read_bag(ns.bag, set(ns.topics) if ns.topics else None))
    if not messages:
        raise BagError(f'no messages{" on " + " ".join(ns.topics) if ns.topics else ""} in {ns.bag}')
    relay = None
    if ns.foxglove is not None:
        from ..ros.foxglove import FoxgloveRelay
        relay = FoxgloveRelay(ns.foxglove_host, ns.foxglove, f'uav_dmpc replay of {ns.bag}')
        print(f'serving the replay to Foxglove on ws://{ns.foxglove_host}:{relay.port}', flush=True)
    from ..ros.environment import apply_dds_environment
    apply_dds_environment()
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from ..ros.playback import flush, play, publishers, wait_for_subscribers
    from ..ros.swarm_node import shutdown_rclpy

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('uav_dmpc_replay')
    if relay is not None:
        for topic, msgtype, _, _ in messages:
            relay.channel(topic, msgtype)      # advertised before playing: a viewer sees every topic at once
    also = None if relay is None else (lambda topic, msgtype, raw: relay.log(topic, msgtype, raw, time.time_ns()))
    try:
        pubs = publishers(node, messages)
        wait_for_subscribers(node, pubs, ns.wait_for_subscribers)
        # said before the first message goes out: a script (or a test) can start what it disturbs after this line
        print(f'playing {len(messages)} messages on {len(pubs)} topics{" in a loop" if ns.loop else ""}', flush=True)
        count = play(pubs, messages, ns.rate, also)
        while ns.loop:
            count += play(pubs, messages, ns.rate, also)
        flush(pubs)
        print(f'replayed {count} messages on {len(pubs)} topics from {ns.bag}')
        return 0
    finally:
        shutdown_rclpy(node)
        if relay is not None:
            relay.close()


if __name__ == '__main__':
    sys.exit(main())
