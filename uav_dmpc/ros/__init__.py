"""The thin rclpy layer: nodes, message conversions, QoS and DDS environment."""
