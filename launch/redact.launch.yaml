# Redaction before recording (#20, seed App. 7-8): one detector per camera (replaying the
# bag's detection set for each frame it receives), the redactor (plates from those boxes,
# the redactions file's masks and polygons), and a recorder of the redacted images only:
# no raw image is ever recorded.  Play the bag's images into it with the virtual masks
# applied at the source:
#
#   i24-launch launch/redact.launch.yaml bag:=bags/privacy out:=out/redacted \
#       camera:=[P01C01,P01C02] redactions:=redactions.json
#   i24-play bags/privacy --redactions redactions.json --topics /i24/P01C01/image/compressed ...
launch:
  - arg: {name: bag, default: bags/privacy}
  - arg: {name: out, default: out/redacted}
  - arg: {name: redactions, default: ""}
  - arg: {name: camera, default: [P01C01, P01C02, P01C03, P02C01, P02C02, P02C03]}
  - node:
      exec: i24-detector
      name: detector_$(var camera)
      for_each: camera
      param:
        - {name: camera_id, value: $(var camera)}
        - {name: mode, value: replay}
        - {name: detections_bag, value: $(var bag)}
  - node:
      exec: i24-redactor
      name: redactor
      param:
        - {name: cameras, value: $(var camera)}
        - {name: redactions, value: $(var redactions)}
  - node:
      exec: i24-record
      name: recorder
      args: [-e, '^/i24/[^/]+/image/redacted$', /diagnostics, -o, $(var out)]
