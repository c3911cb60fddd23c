# The simulated default robot: the thesis' 5-axis arm (chapter 2.4: a camera on the end-effector,
# joint encoders give the camera pose of every image). Joints 1-3 are CiA 402 drives on CAN,
# joints 4-5 Modbus servos. With spawn_drives: true every command that uses the arm starts
# `armeye sim drives` itself, on a virtual CAN socket and a Modbus TCP port unique to that run;
# the endpoints below are used when the drives are started by hand:
#   armeye sim drives --config configs/sim.yaml &
#   armeye joints --config configs/sim.yaml        (after setting spawn_drives: false)
#   armeye scan --config configs/sim.yaml --out /tmp/door-scan   (spawns the drives itself)
# ARMEYE_CAN_INTERFACE / ARMEYE_MODBUS_TCP override them for parallel runs.
robot:
  name: armeye-sim-5dof

# Encoders: CAN drives 16384 counts per motor turn (4096-line, quadrature) behind 100:1 harmonic
# gears (2.6e5 counts/rad); Modbus servos 10000 counts/turn behind 50:1 (8.0e4 counts/rad).
joints:
  - {name: waist, bus: can, node_id: 1, counts_per_rev: 16384, gear_ratio: 100,
     zero_offset_counts: 0, min_rad: -2.9, max_rad: 2.9,
     max_velocity_rad_s: 1.0, max_acceleration_rad_s2: 3.0}
  - {name: shoulder, bus: can, node_id: 2, counts_per_rev: 16384, gear_ratio: 100,
     zero_offset_counts: 0, min_rad: -1.7, max_rad: 1.7,
     max_velocity_rad_s: 1.0, max_acceleration_rad_s2: 3.0}
  - {name: elbow, bus: can, node_id: 3, counts_per_rev: 16384, gear_ratio: -100,
     zero_offset_counts: 0, min_rad: -2.5, max_rad: 2.5,
     max_velocity_rad_s: 1.2, max_acceleration_rad_s2: 4.0}
  - {name: wrist_pitch, bus: modbus, unit_id: 4, counts_per_rev: 10000, gear_ratio: 50,
     zero_offset_counts: 0, min_rad: -2.0, max_rad: 2.0,
     max_velocity_rad_s: 1.5, max_acceleration_rad_s2: 6.0}
  - {name: wrist_roll, bus: modbus, unit_id: 5, counts_per_rev: 10000, gear_ratio: 50,
     zero_offset_counts: 0, min_rad: -3.0, max_rad: 3.0,
     max_velocity_rad_s: 2.0, max_acceleration_rad_s2: 8.0}

can:
  interface: "virtual:/tmp/armeye-sim.can.sock"
  sync_period_us: 4000        # 250 Hz control cycle
  heartbeat_period_ms: 20
  heartbeat_timeout_ms: 1000  # generous: the simulated drives share a loaded CPU
  sdo_timeout_ms: 100
  pdo_timeout_cycles: 10

modbus:
  tcp: "127.0.0.1:15020"
  timeout_ms: 100             # per request; a healthy exchange on 127.0.0.1 takes ~0.1 ms, but
                              # the simulated servos share the CPU with the reconstruction
  retries: 1
  word_order: big
  registers: {control_word: 0, target: 1, status_word: 3, actual_position: 4,
              actual_velocity: 6, fault_code: 8}
  estop_discrete_input: 0

# Standard Denavit-Hartenberg table of a CRS A255-like arm (254 mm links), base to flange. With
# the wrist-roll axis vertical the flange points down and the camera, mounted off that axis,
# looks horizontally: waist, shoulder and elbow place it, pitch keeps the roll axis vertical and
# roll turns the camera's heading, so the 5 joints hold a level camera anywhere in reach.
kinematics:
  convention: standard
  chain:
    - {joint: waist,       a_m: 0.0,   alpha_deg: 90, d_m: 0.254, theta_offset_deg: 0}
    - {joint: shoulder,    a_m: 0.254, alpha_deg: 0,  d_m: 0.0,   theta_offset_deg: 90}
    - {joint: elbow,       a_m: 0.254, alpha_deg: 0,  d_m: 0.0,   theta_offset_deg: 0}
    - {joint: wrist_pitch, a_m: 0.0,   alpha_deg: 90, d_m: 0.0,   theta_offset_deg: 90}
    - {joint: wrist_roll,  a_m: 0.0,   alpha_deg: 0,  d_m: 0.05,  theta_offset_deg: 0}
  ik: {max_iterations: 200, position_tolerance_m: 1.0e-5, orientation_tolerance_deg: 0.005}

# The control cycle (its own thread).
control:
  rate_hz: 250
  history_s: 5
  realtime_priority: 20         # SCHED_FIFO when allowed (reported in the scan summary)
  max_following_error_deg: 15   # the drives brake on a v^2/2a curve: they lag fast moves
  settle: {position_tolerance_deg: 0.02, velocity_tolerance_deg_s: 0.3, cycles: 25}

# The end-effector camera: the thesis' Basler A601f with a 16 mm lens (the scene's sensor gives
# the intrinsics in simulation). Hand-eye: optical axis = flange x, image down = flange z (the
# roll axis), 6 cm below and 3 cm in front of the flange.
camera:
  type: sim
  T_flange_camera: {position_m: [0.03, 0.0, 0.06], rpy_deg: [90, 0, 90]}

# The thesis' scan: 17 positions 1 cm apart on a horizontal line along the image's x axis,
# centred on the target reference pose, reference = the middle one.
scanner:
  poses: 17
  spacing_m: 0.01
  reference: middle
  target: {position_m: [0.35, 0.0, 0.33], look_at_m: [1.0, 0.0, 0.33]}
  ik_seed_deg: [0, -17, -86, -77, 0]   # the "ready" posture: elbow up, roll axis vertical
  settle_timeout_s: 10
  capture_timeout_s: 2
  max_stamp_offset_s: 0.02
  max_capture_velocity_deg_s: 0.5

simulation:
  spawn_drives: true
  drives:
    noise_counts: 0.5
    realtime_priority: 25   # SCHED_FIFO when allowed: real drives do not share the host's CPU
    faults: []    # e.g. [{joint: shoulder, type: silent_heartbeat, after_s: 5}]
  # The simulated camera (camera.type: sim) renders this scene at FK(encoder readings) x hand-eye.
  scene: scenes/door/paint-lever.yaml   # relative to this file; armeye scan --scene replaces it
  scene_placement: align_reference      # the scene's reference view lands on scanner.target
  camera: {fps: 15, sensor_noise: true, projector: true, threads: 1}   # leave a core to the drives
  ideal_joints: false                   # true: in-process ideal drives instead of the above

# armeyed on this robot (docs/daemon.md), over loopback DDS:
#   CYCLONEDDS_URI=file://$PWD/configs/cyclonedds-loopback.xml armeyed --config configs/sim.yaml \
#     --state-dir /tmp/armeyed
# Each request mode has its own view of the simulated world: a door for DOOR_HANDLE, a table for
# OBJECTS and OBJECT_AT_PIXEL. The 5-axis arm holds a camera pitched down only when it looks along
# its own radius, so the table view scans along that direction.
daemon:
  state_dir: /var/lib/armeyed      # --state-dir and systemd's $STATE_DIRECTORY take precedence
  arm: {driver: robot}             # the joints above, owned by the robot that scans
  acquisition:
    source: robot
    views:
      door_handle: {scene: scenes/door/wood-lever.yaml}
      objects:
        scene: scenes/tabletop/clutter-1.yaml
        target: {position_m: [0.38, 0.0, 0.25], look_at_m: [0.928, 0.0, 0.006]}   # 24 deg down
        direction_base: [1, 0, 0]
        scene_placement: {position_m: [0.648, 0.0, -0.886], yaw_deg: 0}   # objects ~0.95 m away
  processing:
    depth: fast
    handle: thesis
    objects: ch3                   # thesis chapter 3: every object
    object_at_pixel: ch4           # thesis chapter 4: the object at the clicked pixel
    segment_params: segment_params.yaml
dds:
  frame_id: base_link
