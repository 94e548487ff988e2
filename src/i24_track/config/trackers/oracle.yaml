# Oracle: truth identities on the same detections; Table 3: phi_min 0.1.
name: oracle
min_confidence: 0.01
min_iou: 0.1
nms_iou: 0.1
min_length: 10
