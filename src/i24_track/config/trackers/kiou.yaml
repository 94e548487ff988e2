# Kalman-IOU: greedy IoU against Kalman-predicted boxes; Table 3: sigma_high 0.5, NMS 0.1,
# phi_min 0.1.  Gaps are interpolated when tracks are written out.
name: kiou
association: single
metric: iou
solver: greedy
motion: kalman
min_confidence: 0.5
min_iou: 0.1
nms_iou: 0.1
max_age_s: 2.0
min_hits: 2
min_length: 10
# Birth and duplicate rules in bird's-eye roadway space (not in Table 3): footprints of two
# vehicles never overlap, so the state-space NMS threshold decides "one vehicle" throughout.
speed_prior_radius_ft: 300.0
duplicate_iou: 0.1
birth_nms_iou: 0.1
