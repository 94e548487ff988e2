# The default scenario's graph on four machines: two camera hosts (six cameras each), two
# tracker hosts with a road seam between them at x = 2,992.5 ft (the middle of the covered
# road); the second tracker host also merges the shards and records.  Replace the addresses
# with your machines', then on each machine, from the repository:
#
#   .venv/bin/i24-deploy deploy/default-4-hosts.yaml --host trk2 --start
#   .venv/bin/i24-play bags/default --topics /i24/P01C01/boxes_image ...   # on cam1, cam2
#
# (`i24-deploy deploy/default-4-hosts.yaml --host cam1` prints that host's environment and
# commands, the player's topics among them.)  tests/integration/test_multihost.py runs this
# graph on four network namespaces of one machine.
format: i24-deployment
name: default-4-hosts
ros:
  domain_id: 24
  discovery: subnet        # ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET on every host
  static_peers: true       # ROS_STATIC_PEERS: the other hosts' addresses (no multicast needed)
graph:
  calibration: bags/default/calibration
  detector_mode: none      # the cameras' boxes are replayed from the bag (i24-play)
tracking:
  tracker: bytetrack_l2
  latency_window_s: 0.5
  overlap_ft: 800
  shards:
    lo: {direction: both, x_ft: [null, 2992.5]}
    hi: {direction: both, x_ft: [2992.5, null]}
hosts:
  cam1: {address: 192.168.24.11, cameras: [P01C01, P01C02, P01C03, P02C01, P02C02, P02C03]}
  cam2: {address: 192.168.24.12, cameras: [P03C01, P03C02, P03C03, P04C01, P04C02, P04C03]}
  trk1: {address: 192.168.24.21, shards: [lo]}
  trk2: {address: 192.168.24.22, shards: [hi], merger: true, record: out/multihost_tracks}
