# Evaluation set of issue #19: the default road with poles that lean and sway ten times
# as much as the default's (a few feet of drift within the two minutes), tracked with the
# reference homographies: the boxes of neighbouring cameras disagree on where a vehicle is.
name: eval_drift
duration_s: 120.0
road:
  source: builtin
  poles: 4
  cameras_per_pole: 3
  pole_spacing_ft: 600.0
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
  tilt_rad_per_hour: 0.04
  fluctuation_rad: 0.006
  fluctuation_period_s: 60.0
  reference_noise_px: 1.0
  pivot: base
render:
  enabled: false
