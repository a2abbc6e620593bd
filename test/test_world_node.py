"""When the built-in world flies a tick: a real WorldNode in this process, fed message by message.

At --rate max tick k's odometry needs the commands of tick k-1 and the leader's plan of tick k-1
(its input flies the reference), not the leader's plan of tick k; in real time the leader's plan
of tick k starts it.
"""
import numpy as np
import pytest

from uav_dmpc.core.config import load_config
from uav_dmpc.core.leader import Leader

EPOCH = 1_000_000_000_000


@pytest.fixture(params=['max', 'realtime'])
def world(repo, request):
    import rclpy

    from uav_dmpc.ros.cdr import read_odometry
    from uav_dmpc.ros.world_node import WorldNode
    rclpy.init(args=['--ros-args', '-p', f'config_file:={repo / "config" / "paper.yaml"}',
                     '-p', f'rate:={request.param}'])
    node = WorldNode()
    cfg = load_config(repo / 'config' / 'paper.yaml')
    flown: dict[int, set[int]] = {}     # tick -> the UAVs whose odometry of it went out

    def sent(uav, data):
        stamp = read_odometry(data).header.stamp
        flown.setdefault(round((stamp.sec * 10**9 + stamp.nanosec - EPOCH) / (cfg.dt * 1e9)), set()).add(uav)
    for i, pub in node.odom_pubs.items():
        pub.publish = lambda data, _i=i: sent(_i, data)
    for pub in node.truth_pubs.values():
        pub.publish = lambda data: None
    yield node, cfg, flown, request.param
    node.destroy_node()
    rclpy.try_shutdown()


def test_the_world_flies_a_tick_on_its_commands_at_max_rate_and_on_the_leader_in_real_time(world):
    from uav_dmpc.ros.conversions import command_to_msg, plan_to_msg, tick_stamp
    node, cfg, flown, rate = world
    leader = Leader(cfg.leader_initial_state, cfg.dt, cfg.horizon)
    everyone = {0, *cfg.ids}

    def leader_plan(k):
        node.on_leader(plan_to_msg(leader.plan(k), cfg.dt, EPOCH))
        leader.advance()

    def commands(k, uavs):
        for i in uavs:
            node.on_command(i, command_to_msg(np.array([0.1, 0.0, 0.0]), tick_stamp(k, cfg.dt, EPOCH)))

    leader_plan(0)
    assert flown == {0: everyone}
    commands(0, cfg.ids[:-1])
    assert 1 not in flown                          # a command of tick 0 still missing: waited for
    commands(0, cfg.ids[-1:])
    if rate == 'max':
        assert flown[1] == everyone                # the commands are in: flown before the leader's tick-1 plan
    else:
        assert 1 not in flown                      # real time: the leader's tick-1 plan starts tick 1
    leader_plan(1)
    assert flown[1] == everyone and 2 not in flown
    commands(1, cfg.ids)
    if rate == 'realtime':
        assert 2 not in flown
        leader_plan(2)
    assert flown[2] == everyone
    assert not node.drops.summary()               # the leader's plan of a tick already flown is not a duplicate
