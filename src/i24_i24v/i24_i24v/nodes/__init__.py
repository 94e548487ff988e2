"""ROS adapters of i24_i24v (rclpy only here)."""
