"""Sending commands to a flying swarm's leader node: a path, a formation, obstacles; a stop or resume service call."""
from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from ..core.scene import FormationChange, Obstacle
from . import interface
from .conversions import formation_to_msg, obstacles_to_msgs


def _send(node: Any, topic: interface.Topic, msg: Any, timeout: float) -> bool:
    """Publish ``msg`` on ``topic`` once a subscriber took it, and wait for its acknowledgement; False if none came."""
    import rclpy

    pub = node.create_publisher(type(msg), topic.name, topic.profile())
    end = time.monotonic() + timeout
    while pub.get_subscription_count() < 1:
        if time.monotonic() > end:
            return False
        rclpy.spin_once(node, timeout_sec=0.05)
    pub.publish(msg)
    return bool(pub.wait_for_all_acked(rclpy.duration.Duration(seconds=max(0.1, end - time.monotonic()))))


def send_formation(node: Any, change: FormationChange, timeout: float) -> bool:
    """Publish a uav_dmpc_msgs/Formation on /swarm/formation; False if no run took it."""
    return _send(node, interface.FORMATION, formation_to_msg(change), timeout)


def send_obstacles(node: Any, obstacles: Sequence[Obstacle], timeout: float) -> bool:
    """Publish the whole obstacle set (uav_dmpc_msgs/ObstacleArray, world frame) on /swarm/obstacles."""
    from uav_dmpc_msgs.msg import ObstacleArray

    msg = ObstacleArray(obstacles=obstacles_to_msgs(obstacles))
    msg.header.frame_id = 'world'
    msg.header.stamp = node.get_clock().now().to_msg()
    return _send(node, interface.OBSTACLES, msg, timeout)


def send_path(node: Any, waypoints: Sequence[Sequence[float]], timeout: float) -> bool:
    """Publish a nav_msgs/Path of ``waypoints`` (world frame) once a subscriber took the topic; False if none came."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path

    msg = Path()
    msg.header.frame_id = 'world'
    msg.header.stamp = node.get_clock().now().to_msg()
    for x, y, z in waypoints:
        pose = PoseStamped()
        pose.header = msg.header
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = float(x), float(y), float(z)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return _send(node, interface.PATH, msg, timeout)


def call_trigger(node: Any, service: str, timeout: float) -> tuple[bool, str] | None:
    """Call a std_srvs/Trigger service of the run: (success, message), or None if no server answered in time."""
    import rclpy
    from std_srvs.srv import Trigger

    client = node.create_client(Trigger, service)
    end = time.monotonic() + timeout
    if not client.wait_for_service(timeout_sec=timeout):
        return None
    future = client.call_async(Trigger.Request())
    rclpy.spin_until_future_complete(node, future, timeout_sec=max(0.1, end - time.monotonic()))
    if not future.done() or future.result() is None:
        return None
    result = future.result()
    return bool(result.success), str(result.message)
