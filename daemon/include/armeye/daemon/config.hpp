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
//     arm: {driver: none | ideal | buses, joints: [j1, ...], initial_rad: [...]}
//     acquisition: {source: replay, replay_scan: <armeye-scan/1 folder>}
//     processing: {depth: fast, handle: thesis, objects: ground_truth}
//   dds:
//     domain_id: 0                  # default: $ROS_DOMAIN_ID, else 0
//     frame_id: base_link           # header.frame_id of everything 3-D
//     joint_states_rate_hz: 50
//
// Relative paths are relative to the configuration file's folder.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace armeye::daemon {

struct ArmConfig {
  std::string driver =
      "none";  ///< "none" (no arm: replay only) or "mirror" (ideal simulated joints)
  std::vector<std::string> joints;
  std::vector<double> initial_rad;
};

struct AcquisitionConfig {
  std::string source = "replay";  ///< "replay": re-process a recorded armeye-scan/1 folder
  std::filesystem::path replay_scan;
};

struct ProcessingConfig {
  std::string depth = "fast";            ///< fast | thesis | ground_truth
  std::string handle = "thesis";         ///< thesis | ground_truth
  std::string objects = "ground_truth";  ///< ground_truth (until segmentation lands)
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
                                    const std::vector<std::string>& available_objects) const;
};

/// Reads the daemon: and dds: sections of `path` (both optional; defaults apply). Keys of the
/// wrong type and unknown keys in these sections are reported in *problems (one line each,
/// naming the key) and leave the default in place. Throws std::runtime_error naming the file
/// when it cannot be read or is not YAML.
DaemonConfig LoadDaemonConfig(const std::filesystem::path& path,
                              std::vector<std::string>* problems);

}  // namespace armeye::daemon
