"""rclpy adapters of i24_track: the roadway projector and the tracker node."""
