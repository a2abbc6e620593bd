"""Offline analysis of recorded runs: the paper's figures, the HTML report, the reproduction, evaluation.

None of it needs a ROS graph, and none of it loads rclpy (test_layers checks both ways).
"""
