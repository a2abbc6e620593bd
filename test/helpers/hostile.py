"""Test helper process: a hostile publisher on /uav3/predicted_trajectory of a run of config/paper.yaml.

    python hostile.py SUBSCRIBERS RUN_ID

It is given the run's id (a test starts bringup with --run-id RUN_ID; anyone on the domain can
read it off a plan: the id tells runs apart, it authenticates no one). It prints PUBLISHING once
its messages are built and its publisher is up, before the run it disturbs is started, and
publishes every 0.1 s from then until killed, one message of each kind a swarm meets from a
broken or foreign publisher: arrays of 500 points, uav_id 99, NaN positions, another UAV's
plan (uav_id 5), tick 10**9, the wrong dt, a valid plan of another run (a stale publisher),
and a relayed leader state from 1000 ticks ahead. It prints MATCHED once SUBSCRIBERS of the
run's subscriptions have matched its publisher.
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
    stale = plan(run_id ^ 1, tick=tick)                         # a plausible plan of another run
    future = plan(run_id, tick=tick)                            # a relayed leader state 'newer' than any to come
    future.leader_tick, future.leader_state = tick + 1000, [1e6] * 6
    return [huge, foreign, nan, copied, far, wrong_dt, stale, future]


def main(subscribers, run_id):
    apply_dds_environment()   # the run's fast-discovery profile: the swarm's nodes discover this publisher at once
    rclpy.init()
    node = rclpy.create_node('hostile')
    topic = trajectory(3)
    bursts = [hostile_messages(tick, run_id) for tick in range(61)]   # built once: publishing stays fast
    pub = node.create_publisher(topic.msg_class, topic.name, topic.profile())
    print('PUBLISHING', flush=True)
    matched = False
    for n in iter(int, 1):
        for msg in bursts[n % 61]:
            pub.publish(msg)
        if not matched and pub.get_subscription_count() >= subscribers:
            matched = True
            print('MATCHED', flush=True)
        time.sleep(0.1)


if __name__ == '__main__':
    try:
        main(int(sys.argv[1]), int(sys.argv[2], 0))
    except KeyboardInterrupt:
        pass
