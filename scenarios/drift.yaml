# Homography drift (issue #7): 2 poles x 2 cameras, 20 minutes.  Detections and truth at
# 10 Hz; frames only at 1 fps (every 10th step), enough for 1-minute background averages.
# The poles lean with the sun (a slow tilt) and sway with clouds and wind (periods of
# minutes), so the reference homographies drift by several feet.  They lean about their
# feet (the cameras move, and what stands above the road shifts against it), and a sound
# wall and light poles stand beside the road with shadows that turn with the sun.
name: drift
duration_s: 1200.0
fps: 10.0
road:
  source: builtin
  poles: 2
  cameras_per_pole: 2
  pole_spacing_ft: 600.0
  camera_height_ft: 110.0
  length_ft: 4000.0
traffic:
  demand_veh_h: 4000.0
  warmup_s: 120.0
  bottleneck_x_ft: 3000.0
  bottleneck_speed_mph: 20.0
  bottleneck_lanes_closed: 1
  bottleneck_start_s: 400.0
  bottleneck_duration_s: 200.0
drift:
  tilt_rad_per_hour: 0.04
  fluctuation_rad: 0.006
  fluctuation_period_s: 600.0
  reference_noise_px: 1.0
  pivot: base
render:
  enabled: true
  jpeg_quality: 85
  noise_sigma: 2.0
  every_n_frames: 10
  roadside: true
