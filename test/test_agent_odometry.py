"""An agent's x_i(k) from its vehicle's odometry: exact, flown to the tick, or stale and flagged.

A real AgentNode in this process (an external vehicle, real time), fed message by message.
"""
import time

import numpy as np
import pytest

from uav_dmpc.core.config import load_config
from uav_dmpc.core.leader import Leader
from uav_dmpc.core.model import step, zero_input_prediction
from uav_dmpc.core.plan import Plan


@pytest.fixture
def agent8(repo):
    import rclpy

    from uav_dmpc.ros.agent_node import AgentNode
    rclpy.init(args=['--ros-args', '-r', '__node:=uav8', '-p', f'config_file:={repo / "config" / "paper.yaml"}',
                     '-p', 'uav_id:=8', '-p', 'rate:=realtime', '-p', 'vehicles:=external'])
    node = AgentNode()
    sent = []
    node.pub.publish = sent.append           # what it publishes, kept for the test
    yield node, sent
    node.destroy_node()
    rclpy.try_shutdown()


def test_odometry_is_taken_flown_to_the_tick_or_flagged_stale(repo, agent8):
    from uav_dmpc.ros.cdr import read_trajectory
    from uav_dmpc.ros.conversions import msg_to_plan, plan_to_msg, state_to_odometry, tick_stamp
    cfg = load_config(repo / 'config' / 'paper.yaml')
    node, sent = agent8
    epoch = time.time_ns() + 50_000_000                       # tick 0 is now: nothing is behind the clock
    leader = Leader(cfg.leader_initial_state, cfg.dt, cfg.horizon)

    def tick(k):
        for j in (6, 10):                                     # the neighbours' plans of tick k-1 are in
            x0 = cfg.uav(j).initial_state
            node.on_neighbour(j, plan_to_msg(Plan(j, k - 1, zero_input_prediction(x0, cfg.horizon, cfg.dt),
                                                  np.zeros((cfg.horizon, 3))), cfg.dt, epoch))
        msg = plan_to_msg(leader.plan(k), cfg.dt, epoch)
        leader.advance()
        node.on_leader(msg)
        return msg_to_plan(read_trajectory(sent[-1], cfg.horizon + 1))     # the bytes it published

    def odometry(x, at_ns):
        node.on_odometry(state_to_odometry(8, x, tick_stamp(0, cfg.dt, at_ns)))

    x0 = cfg.uav(8).initial_state + [0.3, -0.2, 0.0, 0.0, 0.1, 0.0]   # not where the config says: the vehicle is
    odometry(x0, epoch)
    p0 = tick(0)
    assert np.array_equal(p0.states[0], x0)                 # stamped at tick 0: taken as is
    x1 = p0.states[1] + 0.05
    odometry(x1, epoch + 190_000_000)                       # 10 ms before tick 1
    p1 = tick(1)
    assert np.allclose(p1.states[0], step(x1, p0.inputs[0], 0.01))       # flown 10 ms to the tick
    p2 = tick(2)                                            # newest report 0.21 s before tick 2: still flown
    assert np.allclose(p2.states[0], step(x1, p1.inputs[0], 0.21))
    assert node.stale_count == 0
    p3 = tick(3)                                            # 0.41 s > run.odometry_max_age: stale
    assert node.stale_count == 1
    assert np.array_equal(p3.states[0], p2.states[1])       # its own prediction x*(1|2), not an old report
