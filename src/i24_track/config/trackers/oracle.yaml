# Oracle: truth identities on the same detections, through the same Kalman filter;
# Table 3: phi_min 0.1.  No tentative phase and no duplicate removal (truth ids are unique).
name: oracle
association: oracle   # the cascade policy: boxes take the identity of the truth they overlap
min_confidence: 0.01
min_iou: 0.1
nms_iou: 0.1
max_age_s: 2.0
min_hits: 1
duplicate_iou: 1.0
min_length: 10
