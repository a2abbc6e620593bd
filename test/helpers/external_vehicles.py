"""Test helper process: vehicles that are not uav_dmpc's, as a driver or a simulator would be.

It imports nothing of uav_dmpc: plain rclpy, nav_msgs and geometry_msgs. For every UAV of a
configuration file (UAV 0, the tracked one, included) it holds the latest acceleration on
/uav{i}/cmd_accel (zero-order hold; UAV 0 takes none and flies at constant velocity),
integrates it at 50 Hz over the wall time that passed, and publishes /uav{i}/odom at 50 Hz,
stamped with the wall clock. The vehicles fly from their initial states from the moment this
process starts, as vehicles already in the air do (a hover is v = 0), and the swarm takes them
wherever they are when its tick 0 comes.

    python external_vehicles.py CONFIG.yaml
"""
import os
import sys
import time

import rclpy
import yaml
from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy

RATE_HZ = 50.0


class Vehicles:
    def __init__(self, node, config):
        self.node = node
        states = {0: config['leader']['initial_state']}
        for n, uav in enumerate(config['uavs']):
            states[uav.get('id', n + 1)] = uav['initial_state']
        self.state = {i: [float(x) for x in s] for i, s in states.items()}
        self.accel = {i: [0.0, 0.0, 0.0] for i in states}
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.pubs = {i: node.create_publisher(Odometry, f'uav{i}/odom', qos) for i in states}
        for i in states:
            if i:
                node.create_subscription(AccelStamped, f'uav{i}/cmd_accel', self.on_command(i), qos)
        self.last = time.time()
        node.create_timer(1.0 / RATE_HZ, self.tick)

    def on_command(self, i):
        def take(msg):
            a = msg.accel.linear
            self.accel[i] = [a.x, a.y, a.z]
        return take

    def tick(self):
        now = time.time()
        h, self.last = now - self.last, now
        stamp = time.time_ns()
        for i, (px, py, pz, vx, vy, vz) in self.state.items():
            ax, ay, az = self.accel[i]
            self.state[i] = [px + vx * h + 0.5 * ax * h * h, py + vy * h + 0.5 * ay * h * h,
                             pz + vz * h + 0.5 * az * h * h, vx + ax * h, vy + ay * h, vz + az * h]
            msg = Odometry()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
            msg.header.frame_id = 'world'
            msg.child_frame_id = f'uav{i}/base_link'
            p, v = msg.pose.pose.position, msg.twist.twist.linear
            p.x, p.y, p.z, v.x, v.y, v.z = self.state[i]
            msg.pose.pose.orientation.w = 1.0
            self.pubs[i].publish(msg)


def load(path):
    """The configuration file with its include: chain merged (mappings key by key), as uav_dmpc reads it."""
    with open(path) as f:
        config = yaml.safe_load(f)
    include = config.pop('include', None)
    if include is None:
        return config
    base = load(os.path.join(os.path.dirname(path), include))

    def merge(a, b):
        for k, v in b.items():
            a[k] = merge(a[k], v) if isinstance(v, dict) and isinstance(a.get(k), dict) else v
        return a
    return merge(base, config)


def main(path):
    config = load(path)
    rclpy.init()
    node = rclpy.create_node('external_vehicles')
    Vehicles(node, config)
    print('READY', flush=True)
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass


if __name__ == '__main__':
    main(sys.argv[1])
