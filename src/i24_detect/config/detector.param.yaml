# Defaults of i24-detector (written by tools/write_schemas.py from
# i24_detect.detector_params; schema: ../schema/detector.schema.json).  Load with
#   i24-detector --ros-args --params-file config/detector.param.yaml
# checkpoint (default: the model shipped in i24_detect/models) and the other
# model parameters are read in mode: model only.
detector:
  ros__parameters:
    camera_id: ''
    mode: replay
    detections_bag: ''
    detections_topic: ''
    device: cpu
    score_threshold: 0.3
    batch: 1
    mask: ''
    threads: 1
