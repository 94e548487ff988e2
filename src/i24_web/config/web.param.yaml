# Defaults of i24-web (written by tools/write_schemas.py from
# i24_web.web_params; schema: ../schema/web.schema.json).  Load with
#   i24-web --ros-args --params-file config/web.param.yaml
web:
  ros__parameters:
    host: 127.0.0.1
    port: 8024
    rate_hz: 10.0
    history_s: 120.0
    history_every_s: 0.5
    camera: ''
    calibration: ''
    camera_rate_hz: 2.0
    nice: 10
