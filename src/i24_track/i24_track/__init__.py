"""i24_track: Roadway projection, trackers (SORT, IOUT, KIOU, ByteTrack, Oracle), tracker node, evaluation."""
