"""rclpy adapters of i24_detect."""
