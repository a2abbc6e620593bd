"""Sends the swarm commands a leader node must refuse, as any ROS 2 node could (no uav_dmpc import).

Prints READY once its publishers exist, sends each bad command once the leader node subscribes
(within 120 s), waits for the acknowledgements and prints SENT.
"""
import math
import sys
import time

import rclpy
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path

from uav_dmpc_msgs.msg import Formation, Obstacle, ObstacleArray

rclpy.init()
node = rclpy.create_node('bad_operator')
pubs = {'formation': node.create_publisher(Formation, '/swarm/formation', 10),
        'obstacles': node.create_publisher(ObstacleArray, '/swarm/obstacles', 10),
        'path': node.create_publisher(Path, '/swarm/path', 10)}
print('READY', flush=True)
end = time.monotonic() + 120
while any(p.get_subscription_count() < 1 for p in pubs.values()):
    if time.monotonic() > end:
        print('no leader node subscribed', file=sys.stderr)
        sys.exit(1)
    rclpy.spin_once(node, timeout_sec=0.05)
pubs['formation'].publish(Formation(shape='hexagon', spacing=4.0))                      # no such shape
pubs['formation'].publish(Formation(ids=[1, 2], offsets=[Point(x=-4.0), Point(x=-8.0)]))  # not the run's UAVs
bad_radius = ObstacleArray(obstacles=[Obstacle(id=1, position=Point(x=30.0, y=0.0), radius=-1.0)])
bad_radius.header.frame_id = 'world'
pubs['obstacles'].publish(bad_radius)
not_finite = ObstacleArray(obstacles=[Obstacle(id=1, position=Point(x=math.nan, y=0.0), radius=1.0)])
pubs['obstacles'].publish(not_finite)
path = Path()
path.header.frame_id = 'world'
pose = PoseStamped()
pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = 40.0, math.inf, 2.0
path.poses.append(pose)
pubs['path'].publish(path)
for p in pubs.values():
    p.wait_for_all_acked(rclpy.duration.Duration(seconds=30))
print('SENT', flush=True)
node.destroy_node()
rclpy.shutdown()
