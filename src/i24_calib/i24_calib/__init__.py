"""i24_calib: Image, state plane and roadway coordinates; homography fitting and re-estimation; homography service."""
