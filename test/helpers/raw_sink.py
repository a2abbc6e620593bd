"""Test helper process: subscribe raw to TOPIC=TYPE pairs, print READY, then print JSON
{topic: [sha256 of each message's serialized bytes, in arrival order]} once COUNT messages came."""
import hashlib
import json
import sys
import time

import rclpy

from uav_dmpc.ros.qos import LATCHED_QOS, STATUS_QOS, TICK_QOS
from uav_dmpc.topic import message_class


def main(count, pairs):
    rclpy.init()
    node = rclpy.create_node('raw_sink')
    got = {}
    for pair in pairs:
        topic, msgtype = pair.split('=')
        qos = LATCHED_QOS if topic == '/swarm/config' else STATUS_QOS if topic == '/swarm/status' else TICK_QOS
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
