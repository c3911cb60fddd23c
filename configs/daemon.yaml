# armeyed's own sections (daemon:, dds:). They may stand alone (this file) or sit beside the
# robot's sections in configs/sim.yaml or a robot's configuration. Keys: daemon/include/armeye/
# daemon/config.hpp and docs/daemon.md. This default re-processes a recorded scan, so it runs on
# any machine: armeyed --config configs/daemon.yaml --state-dir /tmp/armeyed
daemon:
  state_dir: /var/lib/armeyed      # --state-dir and systemd's $STATE_DIRECTORY take precedence
  auto_activate: true
  queue_capacity: 4
  control_rate_hz: 50
  status_rate_hz: 2
  scan_budget:
    max_scans: 50
    max_megabytes: 2048
  arm:
    driver: ideal                 # none | ideal (in-process ideal joints) | buses (CAN/Modbus)
    joints: [joint1, joint2, joint3, joint4, joint5]
    initial_rad: [0.0, -0.6, 1.2, 0.3, 0.0]
  acquisition:
    source: replay                 # replay: re-process a recorded armeye-scan/1 folder; robot:
                                   # the arm scans (configs/sim.yaml)
    replay_scan: ../../shared/data/holo-000-dev/scans/ref010
  processing:
    depth: fast                    # fast | thesis | ground_truth
    handle: thesis                 # thesis | ground_truth
    objects: ch3                   # ch3 (thesis chapter 3 segmentation) | ground_truth
    segment_params: segment_params.yaml   # ch3 parameters (armeye learn writes this format)
    oneclick_params: oneclick_params.yaml # OBJECT_AT_PIXEL's ch4 / bk2010 parameters
dds:
  frame_id: base_link
  joint_states_rate_hz: 50
