# Defaults of i24-homography-estimator (online re-estimation).  Load with
#   i24-homography-estimator --ros-args --params-file config/homography_estimator.yaml
homography_estimator:
  ros__parameters:
    calibration: ""          # reference calibration folder with labeled points (required)
    cameras: [""]            # camera ids; empty = every camera of the calibration
    best_effort: false       # subscribe the images best effort (camera drivers that publish so)
    window_s: 20.0           # background window (s); the offline methods use the seed's 60
    overlap: 0.5             # background overlap fraction
    min_frames: 10           # frames a background needs
    step_s: 10.0             # spacing of the published records (s)
    smoothing_window_s: 60.0 # smallest smoothing half-width (s), widened to min_support
    min_support: 4           # instants a smoothing window must hold
    degree: 1                # 0 = Gaussian mean (the seed's), 1 = Gaussian local line
