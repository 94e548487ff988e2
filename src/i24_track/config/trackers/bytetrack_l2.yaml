# ByteTrack with Euclidean association; Table 3: sigma_high 0.01, NMS 0.1, d_max 10 ft,
# tau_high 0.4.
name: bytetrack_l2
association: byte
metric: l2
solver: hungarian
motion: kalman
min_confidence: 0.01
high: 0.4
low: 0.1            # the second stage takes 0.1 < score < high (the reference ByteTrack)
birth_margin: 0.1
max_distance_ft: 10.0
nms_iou: 0.1
max_age_s: 2.0
min_hits: 2
min_length: 10
# Birth and duplicate rules in bird's-eye roadway space (not in Table 3): footprints of two
# vehicles never overlap, so the state-space NMS threshold decides "one vehicle" throughout.
speed_prior_radius_ft: 300.0
duplicate_iou: 0.1
birth_nms_iou: 0.1
overlap_match: true
