"""What a UAV assumes of a neighbour (eq. 8), and how a lost neighbour is taken back.

The agent node test drives a real AgentNode in this process, message by message, through
the order of events a lossy link produces: neighbour 10 lost, then heard again with a plan
of a tick the UAV has not solved yet (the neighbour is ahead).
"""
import time

import numpy as np
import pytest

from uav_dmpc.core.config import load_config
from uav_dmpc.core.model import assumed_trajectory, zero_input_prediction
from uav_dmpc.core.neighbours import NeighbourBook
from uav_dmpc.core.plan import Plan


@pytest.fixture(scope='module')
def cfg(repo):
    return load_config(repo / 'config' / 'paper.yaml')


def plan_of(cfg, uav, tick):
    """A plan of ``uav`` at ``tick``: its zero-input prediction from x_j(0) moved 0.1 m per tick."""
    x0 = cfg.uav(uav).initial_state.copy()
    x0[0] += 0.1 * tick
    return Plan(uav, tick, zero_input_prediction(x0, cfg.horizon, cfg.dt), np.zeros((cfg.horizon, 3)))


def test_the_tick_k_minus_1_plan_shifted_once_is_the_assumption(cfg):
    book = NeighbourBook({6: cfg.uav(6).initial_state}, cfg.dt, cfg.horizon)
    book.receive(6, 0, plan_of(cfg, 6, 0).states)
    book.receive(6, 1, plan_of(cfg, 6, 1).states)          # early: tick 1 is still solved from tick 0
    out, late = book.assumed(6, 1)
    assert not late and np.array_equal(out, assumed_trajectory(plan_of(cfg, 6, 0).states, cfg.dt))
    out, late = book.assumed(6, 3)                          # tick 2 missing: tick 1 shifted twice, flagged
    assert late and np.array_equal(out, assumed_trajectory(plan_of(cfg, 6, 1).states, cfg.dt, shifts=2))


def test_a_neighbour_followed_again_serves_from_the_tick_after_its_plan(cfg):
    book = NeighbourBook({10: cfg.uav(10).initial_state}, cfg.dt, cfg.horizon)
    book.forget(10)
    book.follow(10, 13, plan_of(cfg, 10, 13).states)
    assert not book.serves(10, 13) and book.serves(10, 14)
    with pytest.raises(ValueError, match='no plan of UAV 10 older than tick 13'):
        book.assumed(10, 13)
    out, late = book.assumed(10, 14)
    assert not late and np.array_equal(out, assumed_trajectory(plan_of(cfg, 10, 13).states, cfg.dt))


def lead(node, msg):
    """The leader's tick-k message, after the world's odometry of tick k (an ideal vehicle: the agent's own x)."""
    from uav_dmpc.ros.conversions import state_to_odometry
    node.on_odometry(state_to_odometry(node.uav_id, node.agent.state, msg.header.stamp))
    node.on_leader(msg)


@pytest.fixture
def agent8(repo):
    import rclpy

    from uav_dmpc.ros.agent_node import AgentNode
    rclpy.init(args=['--ros-args', '-r', '__node:=uav8', '-p', f'config_file:={repo / "config" / "paper.yaml"}',
                     '-p', 'uav_id:=8', '-p', 'rate:=max'])
    node = AgentNode()
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


def test_an_agent_takes_back_a_neighbour_that_rejoins_ahead_of_it(cfg, agent8):
    from uav_dmpc.core.leader import Leader
    from uav_dmpc.ros.conversions import plan_to_msg
    node = agent8
    assert node.agent.neighbour_ids == (6, 10)
    leader = Leader(cfg.leader_initial_state, cfg.dt, cfg.horizon)
    leader_msgs = []
    for k in range(20):
        leader_msgs.append(plan_to_msg(leader.plan(k), cfg.dt))
        leader.advance()
    for k in range(3):                                      # ticks 0..2 with both neighbours
        lead(node, leader_msgs[k])
        for j in (6, 10):
            node.on_neighbour(j, plan_to_msg(plan_of(cfg, j, k), cfg.dt))
    assert node.next_tick == 3
    lead(node, leader_msgs[3])
    node.on_neighbour(6, plan_to_msg(plan_of(cfg, 6, 3), cfg.dt))
    node.watch_neighbours()                                 # 10's plan of tick 2 is in: not behind yet
    node.on_neighbour(10, plan_to_msg(plan_of(cfg, 10, 3), cfg.dt))
    lead(node, leader_msgs[4])                          # tick 4 needs 10's plan of tick 3: in
    node.on_neighbour(6, plan_to_msg(plan_of(cfg, 6, 4), cfg.dt))
    lead(node, leader_msgs[5])                          # tick 5 needs 10's plan of tick 4: never comes
    assert node.next_tick == 5 and node.missing_plans(5) == [10]
    node.watch_neighbours()
    assert node.agent.neighbour_ids == (6, 10)              # --rate max: silent, it is only slow
    node.neighbours.died(10, 'exit code -9')                # bringup's news (/swarm/exits)
    node.watch_neighbours()
    # its process died: lost, tick 5 solved with 6 alone
    assert node.agent.neighbour_ids == (6,) and node.next_tick == 6
    # 10 is heard again with its plan of tick 8, while this UAV waits to solve tick 6
    node.on_neighbour(10, plan_to_msg(plan_of(cfg, 10, 8), cfg.dt))
    for k in (6, 7, 8):
        lead(node, leader_msgs[k])
        node.on_neighbour(6, plan_to_msg(plan_of(cfg, 6, k - 1), cfg.dt))
        assert node.next_tick == k + 1 and node.agent.neighbour_ids == (6,)   # 10's x_j(0|k) is not known yet
    lead(node, leader_msgs[9])                          # tick 9: from 10's plan of tick 8
    assert node.next_tick == 9 and node.agent.neighbour_ids == (6, 10) and node.missing_plans(9) == [6]
    node.on_neighbour(6, plan_to_msg(plan_of(cfg, 6, 8), cfg.dt))
    assert node.next_tick == 10 and node.late_count == 0


def test_an_agent_behind_the_clock_coasts_to_the_current_tick(cfg, repo):
    import rclpy

    from uav_dmpc.core.leader import Leader
    from uav_dmpc.core.model import rollout, shifted_inputs
    from uav_dmpc.ros.agent_node import AgentNode
    from uav_dmpc.ros.conversions import plan_to_msg
    rclpy.init(args=['--ros-args', '-r', '__node:=uav8', '-p', f'config_file:={repo / "config" / "paper.yaml"}',
                     '-p', 'uav_id:=8', '-p', 'rate:=realtime'])
    try:
        node = AgentNode()
        epoch = time.time_ns() - round(2.05e9)     # tick 0 began 2.05 s ago: the clock is at tick 10
        leader = Leader(cfg.leader_initial_state, cfg.dt, cfg.horizon)
        msgs = []
        for _ in range(12):
            msgs.append(plan_to_msg(leader.plan(len(msgs)), cfg.dt, epoch))
            leader.advance()
        lead(node, msgs[0])                 # tick 0 arrives 10 ticks late (the agent was frozen)
        assert node.ticks.coasted == set(range(10)) and node.next_tick == 10   # 0..9 flown, none solved
        first = node.agent.previous
        lead(node, msgs[1])                 # the queue of old ticks: taken silently, not counted as drops
        assert node.drops.total == 0 and node.next_tick == 10
        for j in (6, 10):
            node.on_neighbour(j, plan_to_msg(plan_of(cfg, j, 9), cfg.dt, epoch))
        lead(node, msgs[10])
        assert node.next_tick == 11 and node.agent.previous.tick == 10 and node.agent.previous.status == 'ok'
        # the skipped ticks flew the previous plan shifted (eq. 8; none yet: zero input), and the
        # solve of tick 10 started from where that left the UAV
        x = cfg.uav(8).initial_state
        assert first.tick == 9
        inputs = np.zeros((cfg.horizon, 3))
        for _ in range(10):
            x = rollout(x, inputs, cfg.dt)[1]
            inputs = shifted_inputs(inputs)
        assert np.allclose(node.agent.previous.states[0], x)
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
