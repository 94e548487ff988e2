# Evaluation set of issue #19: the default scenario denser and noisier (+30 % demand,
# 2.5 px corner noise instead of 1.5, more false positives and duplicates), so the
# stop-and-go queue is longer and boxes of neighbours overlap more.
name: eval_dense
duration_s: 60.0
road:
  source: builtin
  poles: 4
  cameras_per_pole: 3
  pole_spacing_ft: 600.0
  length_ft: 6000.0
traffic:
  demand_veh_h: 7150.0
  warmup_s: 150.0
  bottleneck_x_ft: 4200.0
  bottleneck_speed_mph: 10.0
  bottleneck_lanes_closed: 2
  bottleneck_start_s: -110.0
  bottleneck_duration_s: 100.0
render:
  enabled: false
detections:
  corner_noise_px: 2.5
  false_positives_per_frame: 0.4
  duplicate_rate: 0.05
