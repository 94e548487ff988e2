# The instrument hour: the real I-24 MOTION calibration's whole corridor (every camera of
# poles 1-40 with a valid homography, ~21,900 ft of both directions), 60 minutes at 10 Hz,
# detection sets only, a morning peak whose demand exceeds a lane drop near each direction's
# downstream end (queues and stop-and-go waves that travel upstream through many poles),
# the seed's artifacts (App. 8: pole 25 missing, the EB sides of poles 1-7 undefined) and a
# GPS-instrumented fleet beside the full truth.  Streams to a split bag with every core:
#     i24-sim scenarios/instrument.yaml --out bags/instrument
name: instrument
duration_s: 3600.0
fps: 10.0
road:
  source: calibration
  calibration: ../shared/data/i24/calibration_P01_P40
  cameras: [P01-P40]
  x_max_ft: 22800.0
traffic:
  # Demand tuned to the instrument's detection rate (issue #15): the 2-lane bottleneck
  # discharges ~3,350 veh/h, so the peak (1.1 x 4,800 = 5,280 veh/h) grows a queue that
  # reaches the corridor's upstream end after 33 (WB) to 44 (EB) min instead of filling it
  # by minute 20: 543k detections per camera-hour (mean over 227 cameras; the instrument
  # 529k), where 6,000 veh/h gave 754k (SUMO-only runs of the hour had predicted
  # 4,600 veh/h ~0.87 x and 5,200 veh/h ~1.19 x the target).
  demand_veh_h: 4800.0
  warmup_s: 300.0
  # SUMO every 1 s (drivers decide each step), the truth interpolated to 10 Hz: half the
  # SUMO time of 0.5 s steps (~150 CPU-s per direction for the hour instead of ~430 s);
  # the queue still sheds stop-and-go waves upstream
  action_step_s: 1.0
  sumo_step_s: 1.0
  # the morning peak: shares of demand_veh_h from each start (s of the recording)
  demand_profile: {-300: 0.7, 0: 0.8, 600: 0.95, 1200: 1.1, 2100: 1.0, 3000: 0.85}
  bottleneck_x_ft: 18500.0        # SUMO distance: EB at x = 18,500 ft, WB at x ~ 4,000 ft
  bottleneck_speed_mph: 30.0
  bottleneck_lanes_closed: 2
  bottleneck_start_s: -300.0
  bottleneck_duration_s: 3900.0
render:
  enabled: false
detections:
  occlusion: boxes
gps:
  instrumented_fraction: 0.028    # ~270 of the hour's ~9,600 vehicles (0.026 gave ~250)
artifacts:
  missing_poles: ["25"]
  undefined_sides: [P01-P07_EB]
output:
  block_s: 10.0
  split_mb: 1024
  image_truth: false
