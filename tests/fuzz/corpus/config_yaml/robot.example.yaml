# The armeye robot on real hardware: the same 5-axis arm as configs/sim.yaml, joints 1-3 as
# CiA 402 drives on SocketCAN can0 (bring it up first: ip link set can0 up type can bitrate
# 1000000), joints 4-5 as Modbus RTU servos on /dev/ttyUSB0, the camera on /dev/video0.
# Check it with: armeye joints --config configs/robot.example.yaml
robot:
  name: armeye-5dof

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
  interface: "can0"
  sync_period_us: 4000        # 250 Hz control cycle
  heartbeat_period_ms: 20
  heartbeat_timeout_ms: 100
  sdo_timeout_ms: 100
  pdo_timeout_cycles: 5

modbus:
  rtu: {device: /dev/ttyUSB0, baud: 115200, parity: N, data_bits: 8, stop_bits: 1}
  timeout_ms: 10              # RTU at 115200 baud: about 2 ms per request
  retries: 1
  word_order: big
  registers: {control_word: 0, target: 1, status_word: 3, actual_position: 4,
              actual_velocity: 6, fault_code: 8}
  estop_discrete_input: 0

# Measure your arm: the DH table of configs/sim.yaml.
kinematics:
  convention: standard
  chain:
    - {joint: waist,       a_m: 0.0,   alpha_deg: 90, d_m: 0.254, theta_offset_deg: 0}
    - {joint: shoulder,    a_m: 0.254, alpha_deg: 0,  d_m: 0.0,   theta_offset_deg: 90}
    - {joint: elbow,       a_m: 0.254, alpha_deg: 0,  d_m: 0.0,   theta_offset_deg: 0}
    - {joint: wrist_pitch, a_m: 0.0,   alpha_deg: 90, d_m: 0.0,   theta_offset_deg: 90}
    - {joint: wrist_roll,  a_m: 0.0,   alpha_deg: 0,  d_m: 0.05,  theta_offset_deg: 0}

control:
  rate_hz: 250
  realtime_priority: 50          # SCHED_FIFO when the service may (CAP_SYS_NICE); reported
  max_following_error_deg: 2
  settle: {position_tolerance_deg: 0.02, velocity_tolerance_deg_s: 0.3, cycles: 50}

# Intrinsics from your calibration (OpenCV conventions) at the size the camera streams.
camera:
  type: v4l2
  device: /dev/video0
  pixel_format: auto             # GREY, then YUYV, then MJPG
  fps: 15
  buffers: 4
  intrinsics: {width: 656, height: 491, fx: 1616.0, fy: 1616.0, cx: 327.5, cy: 245.0,
               distortion: [0, 0, 0, 0, 0]}
  T_flange_camera: {position_m: [0.03, 0.0, 0.06], rpy_deg: [90, 0, 90]}

scanner:
  poses: 17
  spacing_m: 0.01
  reference: middle
  target: {position_m: [0.35, 0.0, 0.33], look_at_m: [1.0, 0.0, 0.33]}
  ik_seed_deg: [0, -17, -86, -77, 0]
  settle_timeout_s: 15
  capture_timeout_s: 2
  max_stamp_offset_s: 0.02
  max_capture_velocity_deg_s: 0.5

simulation:
  spawn_drives: false
