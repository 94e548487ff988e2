# Evaluation set of issue #19: the real I-24 MOTION geometry (the calibration's poles
# 10-14, both directions, their own camera poses and overlaps) with a lane drop
# downstream, so a queue forms inside the cameras' view.
name: eval_real
duration_s: 120.0
road:
  source: calibration
  calibration: ../shared/data/i24/calibration_P01_P40
  cameras: [P10-P14]
traffic:
  demand_veh_h: 5500.0
  warmup_s: 200.0
  bottleneck_x_ft: 6500.0
  bottleneck_speed_mph: 15.0
  bottleneck_lanes_closed: 2
  bottleneck_start_s: -100.0
  bottleneck_duration_s: 300.0
render:
  enabled: false
