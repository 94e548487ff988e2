# The streaming graph on a scenario bag: a homography service, one detector per camera
# (replaying the bag's detection set for each frame it receives), the roadway projector,
# the tracker and a recorder of the tracks.  Play the bag's images (and homographies) into
# it with `i24-play BAG --topics ...`; tools/demo.py and the integration test do.
#
#   i24-launch launch/graph.launch.yaml bag:=bags/default out:=out/graph_tracks \
#       camera:=[P01C01,P01C02]
launch:
  - arg: {name: bag, default: bags/default}
  - arg: {name: out, default: out/graph_tracks}
  - arg: {name: tracker, default: bytetrack_l2}
  - arg: {name: detector_mode, default: replay}   # model: the shipped RetinaNet on the frames
  - arg: {name: camera, default: [P01C01, P01C02, P01C03, P02C01, P02C02, P02C03,
                                  P03C01, P03C02, P03C03, P04C01, P04C02, P04C03]}
  - node:
      exec: i24-homography-server
      name: homography_server
      param:
        - {name: calibration, value: $(var bag)/calibration}
  - node:
      exec: i24-detector
      name: detector_$(var camera)
      for_each: camera
      param:
        - {name: camera_id, value: $(var camera)}
        - {name: mode, value: $(var detector_mode)}
        - {name: detections_bag, value: $(var bag)}
  - node:
      exec: i24-roadway-projector
      name: roadway_projector
      param:
        - {name: calibration, value: $(var bag)/calibration}
        - {name: cameras, value: $(var camera)}
  - node:
      exec: i24-tracker
      name: tracker
      param:
        - {name: tracker, value: $(var tracker)}
        - {name: latency_window_s, value: 0.5}
  - node:
      exec: i24-record
      name: recorder
      args: [/i24/tracks, /i24/roadway/boxes, /diagnostics, -o, $(var out)]
