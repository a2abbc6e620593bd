"""Files of a run: trajectories.csv / metrics.csv, rosbag2 bags, run folders, installed share files.

Storage knows file formats, not ROS topics: it imports the core and pure-Python libraries
(csv, rosbags), never rclpy, so the nodes and the tools write and read through the same code.
"""
