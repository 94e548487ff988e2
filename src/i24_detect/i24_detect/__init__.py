"""i24_detect: 3D-box detector (torch RetinaNet, two-frame input), training, replay, detector node."""
