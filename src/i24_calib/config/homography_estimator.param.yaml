# Defaults of i24-homography-estimator (written by tools/write_schemas.py from
# i24_calib.estimator_params; schema: ../schema/homography_estimator.schema.json).  Load with
#   i24-homography-estimator --ros-args --params-file config/homography_estimator.param.yaml
homography_estimator:
  ros__parameters:
    calibration: ''
    cameras:
    - ''
    best_effort: false
    window_s: 20.0
    overlap: 0.5
    min_frames: 10
    step_s: 10.0
    smoothing_window_s: 60.0
    min_support: 4
    degree: 1
