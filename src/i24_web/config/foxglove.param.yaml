# Defaults of i24-foxglove (written by tools/write_schemas.py from
# i24_web.foxglove_params; schema: ../schema/foxglove.schema.json).  Load with
#   i24-foxglove --ros-args --params-file config/foxglove.param.yaml
foxglove:
  ros__parameters:
    host: 127.0.0.1
    port: 8765
    cameras:
    - ''
    rate_hz: 10.0
