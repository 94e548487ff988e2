# The embedded default: 4 poles x 3 cameras over ~3,000 ft of a curved I-24-like freeway,
# 60 s at 10 fps, with a lane-drop bottleneck that sends a stop-and-go wave through the
# cameras.  Every key is optional; see src/i24_sim/i24_sim/scenario.py for all of them.
name: default
duration_s: 60.0
fps: 10.0
road:
  source: builtin
  poles: 4
  cameras_per_pole: 3
  pole_spacing_ft: 600.0
  camera_height_ft: 110.0
  length_ft: 6000.0
traffic:
  demand_veh_h: 5500.0
  warmup_s: 150.0
  bottleneck_x_ft: 4200.0
  bottleneck_speed_mph: 10.0
  bottleneck_lanes_closed: 2
  bottleneck_start_s: -110.0
  bottleneck_duration_s: 100.0
drift:
  tilt_rad_per_hour: 0.004
  fluctuation_rad: 0.003
  fluctuation_period_s: 90.0
  reference_noise_px: 1.0
render:
  enabled: true
  jpeg_quality: 75
  noise_sigma: 2.0
detections:
  corner_noise_px: 1.5
  miss_rate: 0.03
  far_miss_rate: 0.25
  occluded_miss_rate: 0.6
  false_positives_per_frame: 0.2
  duplicate_rate: 0.03
  class_confusion: 0.05
gps:
  instrumented_fraction: 0.1
  dropout_rate_per_s: 0.02
  dropout_s: 1.0
  bias_ft: 1.0
