"""Test helper process: subscribe raw to TOPIC=TYPE pairs, print READY, then what arrived.

Once COUNT messages came it prints JSON {topic: [sha256 of each message's serialized
bytes, in arrival order]}.
"""
import hashlib
import json
import sys
import time

import rclpy

from uav_dmpc.ros.interface import message_class, qos_of


def main(count, pairs):
    rclpy.init()
    node = rclpy.create_node('raw_sink')
    got = {}
    for pair in pairs:
        topic, msgtype = pair.split('=')
        qos = qos_of(topic).profile()
        node.create_subscription(message_class(msgtype), topic,
                                 lambda data, t=topic: got.setdefault(t, []).append(hashlib.sha256(data).hexdigest()),
                                 qos, raw=True)
        got.setdefault(topic, [])
    print('READY', flush=True)
    deadline = time.monotonic() + 120
    while sum(len(v) for v in got.values()) < count and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps(got), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main(int(sys.argv[1]), sys.argv[2:])
