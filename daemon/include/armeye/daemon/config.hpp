// armeyed's configuration: the `daemon:` and `dds:` sections of a robot configuration file
// (configs/sim.yaml, configs/robot.example.yaml, or configs/daemon.yaml alone). Other sections
// (the robot, its buses, the camera) belong to the drivers and are read by them.
//
//   daemon:
//     state_dir: /var/lib/armeyed   # scans go to <state_dir>/scans; --state-dir and systemd's
//                                   # $STATE_DIRECTORY take precedence
//     auto_activate: true           # inactive -> active right after start-up
//     queue_capacity: 4             # requests waiting behind the running one; more are refused
//     control_rate_hz: 50           # control loop: joint readings, watchdog, requests
//     status_rate_hz: 2             # rt/armeye/status (also published on every change)
//     scan_budget: {max_scans: 50, max_megabytes: 2048}   # older scans are pruned
//     arm: {driver: none | ideal | buses | robot, joints: [j1, ...], initial_rad: [...]}
//     acquisition:
//       source: replay | robot
//       replay_scan: <armeye-scan/1 folder>          # source replay
//       views:                                       # source robot, simulated camera: per mode
//         door_handle: {scene: <scene.yaml>}         # (OBJECT_AT_PIXEL uses objects)
//         objects: {scene: <scene.yaml>, target: {position_m: [x, y, z], look_at_m: [x, y, z]},
//                   direction_base: [x, y, z], scene_placement: {position_m: [...], yaw_deg: a}}
//     processing: {depth: fast, objects_depth: <depth method>, handle: thesis, objects: ch3,
//                  object_at_pixel: ch4, segment_params: <params.yaml>,
//                  oneclick_params: <oneclick_params.yaml>}
//   dds:
//     domain_id: 0                  # default: $ROS_DOMAIN_ID, else 0
//     frame_id: base_link           # header.frame_id of everything 3-D
//     joint_states_rate_hz: 50
//
// Relative paths are relative to the configuration file's folder.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace armeye::daemon {

struct ArmConfig {
  /// "none" (no arm: replay only), "ideal" (in-process ideal joints), "buses" (the file's CAN and
  /// Modbus joints) or "robot" (the joints of the robot that acquisition source robot drives).
  std::string driver = "none";
  std::vector<std::string> joints;
  std::vector<double> initial_rad;
};

/// What the robot looks at for one request mode (acquisition source robot). Unset members fall
/// back to the robot sections of the file (scanner.target, scanner.direction_base,
/// simulation.scene, simulation.scene_placement).
struct RobotViewConfig {
  std::filesystem::path scene;  ///< simulated camera: the scene rendered for this mode
  std::optional<std::array<double, 3>> target_position_m;  ///< reference camera position (base)
  std::optional<std::array<double, 3>> target_look_at_m;   ///< the point it looks at (base)
  std::optional<std::array<double, 3>> direction_base;     ///< the scan line's direction
  std::optional<std::array<double, 3>> scene_position_m;   ///< T_base_scene translation
  double scene_yaw_deg = 0.0;                              ///< T_base_scene yaw about base z
};

struct AcquisitionConfig {
  /// "replay": re-process a recorded armeye-scan/1 folder; "robot": the arm and camera of the
  /// file's robot sections take the scan (drivers' Robot, the simulated drives and camera in
  /// simulation).
  std::string source = "replay";
  std::filesystem::path replay_scan;
  RobotViewConfig door_view;     ///< views.door_handle
  RobotViewConfig objects_view;  ///< views.objects (also OBJECT_AT_PIXEL)
};

struct ProcessingConfig {
  std::string depth = "fast";     ///< fast | thesis | ground_truth
  std::string handle = "thesis";  ///< thesis | ground_truth
  std::string objects = "ch3";    ///< ch3 (thesis chapter 3 segmentation) | ground_truth
  /// OBJECT_AT_PIXEL: ch4 (one-click, thesis chapter 4) | ch3 | bk2010 (its baselines from the
  /// same click) | objects (the OBJECTS method, keeping the object under the seed)
  std::string object_at_pixel = "ch4";
  std::string objects_depth;  ///< depth method of OBJECTS / OBJECT_AT_PIXEL; empty = depth
  std::filesystem::path segment_params;  ///< ch3 parameters (params.yaml); empty = defaults
  /// OBJECT_AT_PIXEL's ch4 / bk2010 parameters (oneclick_params.yaml); empty = defaults
  std::filesystem::path oneclick_params;
};

struct DaemonConfig {
  std::filesystem::path config_path;  ///< the file it came from
  std::filesystem::path state_dir;
  bool auto_activate = true;
  int queue_capacity = 4;
  double control_rate_hz = 50.0;
  double status_rate_hz = 2.0;
  int max_scans = 50;
  double max_megabytes = 2048.0;
  ArmConfig arm;
  AcquisitionConfig acquisition;
  ProcessingConfig processing;
  std::optional<int> domain_id;  ///< unset: ROS_DOMAIN_ID
  std::string frame_id = "base_link";
  double joint_states_rate_hz = 50.0;

  /// Every problem, one line each, naming the key ("daemon.queue_capacity: must be in [0, 64],
  /// got 100"). Empty when valid. `available_*` list the methods built into this binary.
  std::vector<std::string> Problems(const std::vector<std::string>& available_depth,
                                    const std::vector<std::string>& available_handle,
                                    const std::vector<std::string>& available_objects,
                                    const std::vector<std::string>& available_pixel = {}) const;
};

/// Reads the daemon: and dds: sections of `path` (both optional; defaults apply). Keys of the
/// wrong type and unknown keys in these sections are reported in *problems (one line each,
/// naming the key) and leave the default in place. Throws std::runtime_error naming the file
/// when it cannot be read or is not YAML.
DaemonConfig LoadDaemonConfig(const std::filesystem::path& path,
                              std::vector<std::string>* problems);

}  // namespace armeye::daemon
