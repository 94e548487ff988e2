# Defaults of i24-redactor (written by tools/write_schemas.py from
# i24_redact.redactor_params; schema: ../schema/redactor.schema.json).  Load with
#   i24-redactor --ros-args --params-file config/redactor.param.yaml
redactor:
  ros__parameters:
    cameras:
    - ''
    redactions: ''
    plates: true
    margin_ft: 0.6
    margin_px: 3.0
    jpeg_quality: 90
    plate_fill: black
    bridge: true
    lookahead_frames: 1
    boxes_wait_s: 1.0
    publish_without_boxes: false
