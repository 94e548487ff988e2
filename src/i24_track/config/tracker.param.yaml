# Defaults of i24-tracker (written by tools/write_schemas.py from
# i24_track.tracker_params; schema: ../schema/tracker.schema.json).  Load with
#   i24-tracker --ros-args --params-file config/tracker.param.yaml
# Any field of the preset's tracker config is a parameter too, config.<field>
# (e.g. config: {max_age_s: 3.0} here, or -p config.max_age_s:=3.0).
tracker:
  ros__parameters:
    tracker: bytetrack_l2
    latency_window_s: 0.5
    markers_every: 5
    keep_trajectories: false
    expected_cameras: 0
    step_s: 0.0
    batch_period_s: 0.02
    batch_max_messages: 1000
    shard: ''
