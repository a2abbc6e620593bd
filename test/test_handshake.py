"""READY is a handshake on identity: an endpoint waits for the named nodes of its run, not for a count.

The pure part reads the table (interface.RunNodes); the node part starts a real LeaderNode in this
process beside strangers that outnumber its subscribers, then beside the nodes it needs.
"""
import time

import pytest

from uav_dmpc.core.config import load_config
from uav_dmpc.ros import interface


@pytest.fixture(scope='module')
def cfg(repo):
    return load_config(repo / 'config' / 'paper.yaml')


def run_nodes(cfg, **options):
    world = options.pop('world', True)
    return interface.RunNodes(cfg.ids, {i: cfg.graph.neighbours(i) for i in cfg.ids}, world, False, **options)


def test_each_topic_names_the_nodes_that_take_it_and_the_node_that_gives_it(cfg):
    nodes = run_nodes(cfg, observers=('recorder',), plan_observers=('bringup',))
    assert nodes.readers(interface.trajectory(3)) == {'uav1', 'uav5', 'leader', 'metrics', 'recorder', 'bringup'}
    # bringup takes the agents' plans (to respawn one), not the leader's
    assert nodes.readers(interface.trajectory(0)) == {*(f'uav{i}' for i in cfg.ids), 'world', 'metrics', 'recorder'}
    assert nodes.readers(interface.command(3)) == {'world', 'recorder'}
    assert nodes.readers(interface.odometry(3)) == {'uav3', 'recorder'}
    assert nodes.readers(interface.ground_truth(3)) == {'metrics', 'recorder'}
    assert nodes.readers(interface.METRICS) == {'recorder'} and nodes.readers(interface.STATUS) == set()
    assert nodes.writer(interface.trajectory(0)) == 'leader' and nodes.writer(interface.trajectory(4)) == 'uav4'
    assert nodes.writer(interface.odometry(4)) == 'world' and nodes.writer(interface.METRICS) == 'metrics'
    external = run_nodes(cfg, world=False)
    assert external.writer(interface.odometry(4)) is None          # a vehicle of its own: any publisher
    assert external.readers(interface.command(3)) == set() and external.readers(interface.odometry(0)) == {'leader'}


def spin_until(executor, condition, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
        if condition():
            return True
    return False


def test_strangers_outnumbering_the_run_do_not_make_the_leader_ready_its_named_peers_do(repo, cfg):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from uav_dmpc.ros.leader_node import LeaderNode
    rclpy.init(args=['--ros-args', '-p', f'config_file:={repo / "config" / "paper.yaml"}',
                     '-p', 'rate:=max'])
    executor = SingleThreadedExecutor()
    nodes = []
    try:
        leader = LeaderNode()
        executor.add_node(leader)
        plan = interface.trajectory(0)

        def peer(name, plans_of):
            """A node that takes the leader's plans and gives UAV ``plans_of``'s, as that UAV's agent would."""
            node = rclpy.create_node(name, context=leader.context)
            node.create_subscription(plan.msg_class, plan.name, lambda _: None, plan.profile())
            for uav in plans_of:
                topic = interface.trajectory(uav)
                node.create_publisher(topic.msg_class, topic.name, topic.profile())
            nodes.append(node)
            executor.add_node(node)

        # one stranger with 14 subscriptions to the leader's plans (it needs 12) and every agent's publisher
        stranger = rclpy.create_node('stranger', context=leader.context)
        for _ in range(14):
            stranger.create_subscription(plan.msg_class, plan.name, lambda _: None, plan.profile())
        for uav in cfg.ids:
            topic = interface.trajectory(uav)
            stranger.create_publisher(topic.msg_class, topic.name, topic.profile())
        nodes.append(stranger)
        executor.add_node(stranger)
        assert spin_until(executor, lambda: leader.pub.get_subscription_count() >= 14, 20.0)
        assert not spin_until(executor, leader.matched, 1.0), 'a count of strangers made the leader ready'
        for uav in cfg.ids:
            peer(f'uav{uav}', [uav])
        peer('metrics', [])
        assert not spin_until(executor, leader.matched, 1.0), 'ready without the world, which takes its plans'
        peer('world', [])
        assert spin_until(executor, leader.matched, 20.0), 'the named peers did not make the leader ready'
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
