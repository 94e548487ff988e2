"""ROS adapters of i24_redact (rclpy only here)."""
