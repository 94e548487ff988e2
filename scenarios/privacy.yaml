# Redaction's test scene (#20, seed App. 7): 1080p frames with readable licence plates on
# every vehicle (render.plates: their truth in truth.npz), a house and people walking in one
# camera (their truth: redactions.json beside the bag), 2 poles x 3 cameras, 6 s at 10 fps.
# The plates' legibility before and after i24-redact is measured by bench/bench_redact.py.
name: privacy
duration_s: 6.0
fps: 10.0
road:
  source: builtin
  poles: 2
  cameras_per_pole: 3
  pole_spacing_ft: 600.0
  camera_height_ft: 110.0
  length_ft: 4000.0
  image_width: 1920
  image_height: 1080
  focal_px: 2000.0
traffic:
  demand_veh_h: 5500.0
  warmup_s: 120.0
  bottleneck_x_ft: 2600.0
  bottleneck_start_s: -50.0
  bottleneck_duration_s: 60.0
render:
  enabled: true
  jpeg_quality: 90
  noise_sigma: 2.0
  plates: true
  house_camera: P01C02   # a house and 3 people walking on the shoulder (redactions.json)
detections:
  whole_frame: true      # boxes of every vehicle in view (cut by the border too): their plates show
