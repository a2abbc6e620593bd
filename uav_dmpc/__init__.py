"""uav_dmpc: distributed MPC formation control of a UAV swarm (Drones 2025, 9, 366).

``uav_dmpc.core`` is the pure core (no ROS): model, graph, local MPC controller,
metrics, configuration and the in-process simulator. ``uav_dmpc.ros`` holds the thin
rclpy nodes around it; the command-line tools sit at the package top level.
"""
__version__ = '0.1.0'
