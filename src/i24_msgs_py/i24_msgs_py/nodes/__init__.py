"""rclpy adapters of i24_msgs_py: the bag recorder and player."""
