# Defaults of i24-roadway-projector (written by tools/write_schemas.py from
# i24_track.projector_params; schema: ../schema/roadway_projector.schema.json).  Load with
#   i24-roadway-projector --ros-args --params-file config/roadway_projector.param.yaml
roadway_projector:
  ros__parameters:
    calibration: ''
    cameras:
    - ''
    batch_period_s: 0.02
    batch_max_messages: 1000
    multi_camera_topics:
    - ''
