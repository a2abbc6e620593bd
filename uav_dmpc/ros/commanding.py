"""Sending commands to a flying swarm's leader node: a path on /swarm/path, a stop or resume service call."""
from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from . import interface


def send_path(node: Any, waypoints: Sequence[Sequence[float]], timeout: float) -> bool:
    """Publish a nav_msgs/Path of ``waypoints`` (world frame) once a subscriber took the topic; False if none came."""
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path

    pub = node.create_publisher(Path, interface.PATH.name, interface.PATH.profile())
    end = time.monotonic() + timeout
    while pub.get_subscription_count() < 1:
        if time.monotonic() > end:
            return False
        rclpy.spin_once(node, timeout_sec=0.05)
    msg = Path()
    msg.header.frame_id = 'world'
    msg.header.stamp = node.get_clock().now().to_msg()
    for x, y, z in waypoints:
        pose = PoseStamped()
        pose.header = msg.header
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = float(x), float(y), float(z)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    pub.publish(msg)
    return bool(pub.wait_for_all_acked(rclpy.duration.Duration(seconds=max(0.1, end - time.monotonic()))))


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
