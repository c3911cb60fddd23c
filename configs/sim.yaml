# The simulated default robot: the thesis' 5-axis arm (chapter 2.4: a camera on the end-effector,
# joint encoders give the camera pose of every image). Joints 1-3 are CiA 402 drives on CAN,
# joints 4-5 Modbus servos. With spawn_drives: true every command that uses the arm starts
# `armeye sim drives` itself, on a virtual CAN socket and a Modbus TCP port unique to that run;
# the endpoints below are used when the drives are started by hand:
#   armeye sim drives --config configs/sim.yaml &
#   armeye joints --config configs/sim.yaml        (after setting spawn_drives: false)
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
  heartbeat_timeout_ms: 200   # generous: the simulated drives share a loaded CPU
  sdo_timeout_ms: 100
  pdo_timeout_cycles: 10

modbus:
  tcp: "127.0.0.1:15020"
  timeout_ms: 3
  retries: 1
  word_order: big
  registers: {control_word: 0, target: 1, status_word: 3, actual_position: 4,
              actual_velocity: 6, fault_code: 8}
  estop_discrete_input: 0

simulation:
  spawn_drives: true
  drives:
    noise_counts: 0.5
    faults: []    # e.g. [{joint: shoulder, type: silent_heartbeat, after_s: 5}]
