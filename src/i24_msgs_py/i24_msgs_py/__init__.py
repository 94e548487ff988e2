"""i24_msgs_py: numpy <-> i24_msgs conversion, topic names and QoS, rosbag2/MCAP I/O, recorder and player."""
