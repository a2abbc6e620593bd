"""Test helper process: publish (``pub``) or receive (``sub``) two messages.

One PredictedTrajectory and one SwarmMetrics on /test/trajectory and /test/metrics; the
receiver prints what arrived as JSON.
"""
import json
import sys
import time

import rclpy
from rclpy.node import Node

from uav_dmpc.ros.interface import TICK_QOS
from uav_dmpc.ros.introspection import message_to_dict as message_to_ordereddict
from uav_dmpc_msgs.msg import PredictedTrajectory, SwarmMetrics


def sample_messages():
    import numpy as np

    from uav_dmpc.core.metrics import MetricsValue
    from uav_dmpc.core.plan import FALLBACK, Plan
    from uav_dmpc.ros.conversions import metrics_to_msg, plan_to_msg
    rng = np.random.default_rng(7)
    plan = Plan(uav_id=7, tick=42, states=rng.normal(size=(6, 6)), inputs=rng.normal(size=(5, 3)),
                status=FALLBACK, solver_status='Maximum_Iterations_Exceeded', solve_time=0.00123,
                cost=3.5e2, iterations=17, fallback_count=2, late_neighbours=(5, 9), late_count=4)
    value = MetricsValue(0.91, 0.82, 0.99, 0.5, 0.999, 0.7, 5.88, float('inf'), 9)
    return plan_to_msg(plan, 0.2, epoch_ns=1_700_000_000_123_456_789), metrics_to_msg(42, 0.2, value, 10)


def main(mode):
    rclpy.init()
    node = Node(f'echo_types_{mode}')
    if mode == 'pub':
        traj, metrics = sample_messages()
        pt = node.create_publisher(PredictedTrajectory, '/test/trajectory', TICK_QOS.profile())
        pm = node.create_publisher(SwarmMetrics, '/test/metrics', TICK_QOS.profile())
        deadline = time.monotonic() + 30
        while (pt.get_subscription_count() < 1 or pm.get_subscription_count() < 1) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        pt.publish(traj)
        pm.publish(metrics)
        end = time.monotonic() + 3   # let reliable delivery finish
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
    else:
        got = {}
        node.create_subscription(PredictedTrajectory, '/test/trajectory',
                                 lambda m: got.__setitem__('trajectory', message_to_ordereddict(m)), TICK_QOS.profile())
        node.create_subscription(SwarmMetrics, '/test/metrics',
                                 lambda m: got.__setitem__('metrics', message_to_ordereddict(m)), TICK_QOS.profile())
        print('READY', flush=True)
        deadline = time.monotonic() + 30
        while len(got) < 2 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        print(json.dumps(got, default=str), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main(sys.argv[1])
