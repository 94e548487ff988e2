# Defaults of i24-homography-server (written by tools/write_schemas.py from
# i24_calib.server_params; schema: ../schema/homography_server.schema.json).  Load with
#   i24-homography-server --ros-args --params-file config/homography_server.param.yaml
homography_server:
  ros__parameters:
    calibration: ''
    series:
    - ''
