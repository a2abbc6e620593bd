"""The pure DMPC core: it imports numpy, casadi and yaml, never rclpy."""
