# Defaults of i24-video-source (written by tools/write_schemas.py from
# i24_i24v.video_source_params; schema: ../schema/video_source.schema.json).  Load with
#   i24-video-source --ros-args --params-file config/video_source.param.yaml
video_source:
  ros__parameters:
    video_dir: ''
    cameras:
    - ''
    rate: 1.0
    jpeg_quality: 90
    wait_for_subscribers_s: 0.0
    redactions: ''
    best_effort: false
