# Defaults of i24-track-merger (written by tools/write_schemas.py from
# i24_track.merger_params; schema: ../schema/track_merger.schema.json).  Load with
#   i24-track-merger --ros-args --params-file config/track_merger.param.yaml
track_merger:
  ros__parameters:
    shards:
    - ''
    latency_window_s: 0.5
    markers_every: 5
    gate_x_ft: 6.0
    gate_y_ft: 3.0
    handoff_ft: 250.0
    forget_after_steps: 50
