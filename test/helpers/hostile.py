"""Test helper process: a hostile publisher on /uav3/predicted_trajectory of a run of config/paper.yaml.

It waits for the run's subscribers and the run's first leader plan, whose run id it copies
(anyone on the domain can: the id tells runs apart, it authenticates no one), prints READY,
then publishes every 0.1 s, until killed, one message of each kind a swarm meets from a
broken or foreign publisher: arrays of 500 points, uav_id 99, NaN positions, another UAV's
plan (uav_id 5), tick 10**9, the wrong dt, and a valid plan of another run (a stale publisher).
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


def plan(run_id, uav_id=3, tick=1, horizon=HORIZON, dt=DT, state=(2.0, 10.0, 1.8, 2.5, 0.0, 0.0)):
    inputs = np.zeros((horizon, 3))
    return plan_to_msg(Plan(uav_id=uav_id, tick=tick, states=rollout(np.array(state), inputs, dt), inputs=inputs), dt,
                       run_id=run_id)


def hostile_messages(tick, run_id):
    huge = plan(run_id, horizon=499, tick=tick)                 # consistent arrays, 500 points
    foreign = plan(run_id, uav_id=99, tick=tick)
    nan = plan(run_id, tick=tick)
    nan.positions[2].x = float('nan')
    copied = plan(run_id, uav_id=5, tick=tick, state=(-2.0, 15.0, 1.8, 2.5, 0.0, 0.0))   # UAV 5's plan on UAV 3's topic
    far = plan(run_id, tick=10 ** 9)
    wrong_dt = plan(run_id, tick=tick, dt=0.1)
    stale = plan(run_id ^ 1, tick=tick)                         # a plausible plan of another run (run id ^ 1)
    future = plan(run_id, tick=tick)                            # a relayed leader state 'newer' than any to come
    future.leader_tick, future.leader_state = tick + 1000, [1e6] * 6
    return [huge, foreign, nan, copied, far, wrong_dt, stale, future]


def main(subscribers):
    apply_dds_environment()   # the run's fast-discovery profile: the swarm's nodes discover this publisher at once
    rclpy.init()
    node = rclpy.create_node('hostile')
    topic = trajectory(3)
    pub = node.create_publisher(topic.msg_class, topic.name, topic.profile())
    run_ids = []
    leader = trajectory(0)
    node.create_subscription(leader.msg_class, leader.name, lambda m: run_ids.append(m.run_id), leader.profile())
    bursts = [hostile_messages(tick, 0) for tick in range(61)]   # built once: publishing stays fast
    while pub.get_subscription_count() < subscribers or not run_ids:
        rclpy.spin_once(node, timeout_sec=0.05)
    for burst in bursts:
        for msg in burst:
            msg.run_id = run_ids[0] ^ msg.run_id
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
