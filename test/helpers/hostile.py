"""Test helper process: a hostile publisher on /uav3/predicted_trajectory of a run of config/paper.yaml.

It waits for the run's subscribers, prints READY, then publishes every 0.1 s, until killed,
one message of each kind a swarm meets from a broken or foreign publisher: arrays of 500
points, uav_id 99, NaN positions, another UAV's plan (uav_id 5), tick 10**9, the wrong dt.
"""
import sys
import time

import numpy as np
import rclpy

from uav_dmpc.core.model import rollout
from uav_dmpc.core.plan import Plan
from uav_dmpc.ros.conversions import plan_to_msg
from uav_dmpc.ros.environment import apply_dds_environment
from uav_dmpc.ros.interface import trajectory

HORIZON, DT = 5, 0.2


def plan(uav_id=3, tick=1, horizon=HORIZON, dt=DT, state=(2.0, 10.0, 1.8, 2.5, 0.0, 0.0)):
    inputs = np.zeros((horizon, 3))
    return plan_to_msg(Plan(uav_id=uav_id, tick=tick, states=rollout(np.array(state), inputs, dt), inputs=inputs), dt)


def hostile_messages(tick):
    huge = plan(horizon=499, tick=tick)                 # consistent arrays, 500 points
    foreign = plan(uav_id=99, tick=tick)
    nan = plan(tick=tick)
    nan.positions[2].x = float('nan')
    copied = plan(uav_id=5, tick=tick, state=(-2.0, 15.0, 1.8, 2.5, 0.0, 0.0))   # UAV 5's plan on UAV 3's topic
    far = plan(tick=10 ** 9)
    wrong_dt = plan(tick=tick, dt=0.1)
    return [huge, foreign, nan, copied, far, wrong_dt]


def main(subscribers):
    apply_dds_environment()   # the run's fast-discovery profile: the swarm's nodes discover this publisher at once
    rclpy.init()
    node = rclpy.create_node('hostile')
    topic = trajectory(3)
    pub = node.create_publisher(topic.msg_class, topic.name, topic.profile())
    while pub.get_subscription_count() < subscribers:
        rclpy.spin_once(node, timeout_sec=0.05)
    bursts = [hostile_messages(tick) for tick in range(61)]   # built once: publishing stays fast
    print('READY', flush=True)
    for n in iter(int, 1):
        for msg in bursts[n % 61]:
            pub.publish(msg)
        time.sleep(0.1)


if __name__ == '__main__':
    try:
        main(int(sys.argv[1]))
    except KeyboardInterrupt:
        pass
