"""rclpy adapters of i24_calib."""
