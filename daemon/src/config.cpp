#include "armeye/daemon/config.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "armeye/core/text.hpp"
#include "armeye/daemon/pipeline.hpp"
#include "armeye/io/segment_params_io.hpp"

namespace armeye::daemon {
namespace {

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

/// Reads typed keys of one YAML map, recording type errors and unknown keys.
class Section {
 public:
  Section(const YAML::Node& node, std::string prefix, std::vector<std::string>* problems)
      : node_(node), prefix_(std::move(prefix)), problems_(problems) {
    if (node_ && !node_.IsMap() && !node_.IsNull()) {
      problems_->push_back(prefix_ + ": must be a map");
      node_ = YAML::Node();
    }
  }

  /// True when the key is present and has the type.
  template <typename T>
  bool Get(const std::string& key, T* value, const char* what) {
    known_.insert(key);
    if (!node_ || !node_.IsMap() || !node_[key]) return false;
    try {
      *value = node_[key].as<T>();
      return true;
    } catch (const YAML::Exception&) {
      problems_->push_back(prefix_ + "." + key + ": expected " + what);
      return false;
    }
  }

  Section Child(const std::string& key) {
    known_.insert(key);
    return Section(node_ && node_.IsMap() ? node_[key] : YAML::Node(), prefix_ + "." + key,
                   problems_);
  }

  void RejectUnknown() {
    if (!node_ || !node_.IsMap()) return;
    for (const auto& kv : node_) {
      const std::string k = kv.first.as<std::string>();
      if (!known_.count(k)) problems_->push_back(OneLine(prefix_ + "." + k + ": unknown key"));
    }
  }

 private:
  YAML::Node node_;
  std::string prefix_;
  std::vector<std::string>* problems_;
  std::set<std::string> known_;
};

std::filesystem::path Resolve(const std::filesystem::path& base, const std::filesystem::path& p) {
  if (p.empty() || p.is_absolute()) return p;
  return base / p;
}

}  // namespace

DaemonConfig LoadDaemonConfig(const std::filesystem::path& path,
                              std::vector<std::string>* problems) {
  YAML::Node root;
  {
    std::ifstream in(path);
    if (!in) throw std::runtime_error(path.string() + ": cannot read the configuration file");
    try {
      root = YAML::Load(in);
    } catch (const YAML::Exception& e) {
      throw std::runtime_error(path.string() + ": not valid YAML: " + OneLine(e.what()));
    }
  }
  if (root && !root.IsMap() && !root.IsNull()) {
    throw std::runtime_error(path.string() + ": the configuration must be a YAML map");
  }
  DaemonConfig c;
  c.config_path = path;
  const std::filesystem::path base = path.parent_path();
  Section d(root["daemon"], "daemon", problems);
  std::string state_dir;
  d.Get("state_dir", &state_dir, "a path");
  c.state_dir = Resolve(base, state_dir);
  d.Get("auto_activate", &c.auto_activate, "true or false");
  d.Get("queue_capacity", &c.queue_capacity, "an integer");
  d.Get("control_rate_hz", &c.control_rate_hz, "a number");
  d.Get("status_rate_hz", &c.status_rate_hz, "a number");
  {
    Section b = d.Child("scan_budget");
    b.Get("max_scans", &c.max_scans, "an integer");
    b.Get("max_megabytes", &c.max_megabytes, "a number");
    b.RejectUnknown();
  }
  {
    Section a = d.Child("arm");
    a.Get("driver", &c.arm.driver, "a string");
    a.Get("joints", &c.arm.joints, "a list of names");
    a.Get("initial_rad", &c.arm.initial_rad, "a list of numbers");
    a.RejectUnknown();
  }
  {
    Section a = d.Child("acquisition");
    a.Get("source", &c.acquisition.source, "a string");
    std::string replay;
    a.Get("replay_scan", &replay, "a path");
    c.acquisition.replay_scan = Resolve(base, replay);
    Section views = a.Child("views");
    for (auto [key, view] : {std::pair{"door_handle", &c.acquisition.door_view},
                             std::pair{"objects", &c.acquisition.objects_view}}) {
      Section v = views.Child(key);
      std::string scene;
      if (v.Get("scene", &scene, "a path")) view->scene = Resolve(base, scene);
      std::array<double, 3> xyz;
      auto vec = [&](Section& s, const char* k, std::optional<std::array<double, 3>>* out) {
        if (s.Get(k, &xyz, "a list of 3 numbers")) *out = xyz;
      };
      Section t = v.Child("target");
      vec(t, "position_m", &view->target_position_m);
      vec(t, "look_at_m", &view->target_look_at_m);
      t.RejectUnknown();
      vec(v, "direction_base", &view->direction_base);
      Section p = v.Child("scene_placement");
      vec(p, "position_m", &view->scene_position_m);
      p.Get("yaw_deg", &view->scene_yaw_deg, "a number");
      p.RejectUnknown();
      v.RejectUnknown();
    }
    views.RejectUnknown();
    a.RejectUnknown();
  }
  {
    Section p = d.Child("processing");
    p.Get("depth", &c.processing.depth, "a string");
    p.Get("handle", &c.processing.handle, "a string");
    p.Get("objects", &c.processing.objects, "a string");
    p.Get("objects_depth", &c.processing.objects_depth, "a string");
    p.Get("object_at_pixel", &c.processing.object_at_pixel, "a string");
    std::string params;
    if (p.Get("segment_params", &params, "a path")) {
      c.processing.segment_params = Resolve(base, params);
    }
    if (p.Get("oneclick_params", &params, "a path")) {
      c.processing.oneclick_params = Resolve(base, params);
    }
    p.RejectUnknown();
  }
  d.RejectUnknown();

  Section s(root["dds"], "dds", problems);
  int domain = 0;
  if (s.Get("domain_id", &domain, "an integer")) c.domain_id = domain;
  s.Get("frame_id", &c.frame_id, "a string");
  s.Get("joint_states_rate_hz", &c.joint_states_rate_hz, "a number");
  s.RejectUnknown();
  return c;
}

std::vector<std::string> DaemonConfig::Problems(
    const std::vector<std::string>& available_depth,
    const std::vector<std::string>& available_handle,
    const std::vector<std::string>& available_objects,
    const std::vector<std::string>& available_pixel) const {
  std::vector<std::string> p;
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (state_dir.empty()) {
    p.push_back(
        "daemon.state_dir: not set (give it, --state-dir, or run under systemd's "
        "StateDirectory=)");
  }
  if (queue_capacity < 0 || queue_capacity > 64) {
    p.push_back("daemon.queue_capacity: must be in [0, 64], got " + std::to_string(queue_capacity));
  }
  if (!positive(control_rate_hz) || control_rate_hz > 1000.0) {
    p.push_back("daemon.control_rate_hz: must be in (0, 1000], got " +
                std::to_string(control_rate_hz));
  }
  if (!positive(status_rate_hz) || status_rate_hz > control_rate_hz) {
    p.push_back("daemon.status_rate_hz: must be in (0, control_rate_hz], got " +
                std::to_string(status_rate_hz));
  }
  if (!positive(joint_states_rate_hz) || joint_states_rate_hz > control_rate_hz) {
    p.push_back("dds.joint_states_rate_hz: must be in (0, daemon.control_rate_hz], got " +
                std::to_string(joint_states_rate_hz));
  }
  if (max_scans < 1) {
    p.push_back("daemon.scan_budget.max_scans: must be >= 1, got " + std::to_string(max_scans));
  }
  if (!positive(max_megabytes)) {
    p.push_back("daemon.scan_budget.max_megabytes: must be > 0, got " +
                std::to_string(max_megabytes));
  }
  if (arm.driver == "ideal") {
    if (arm.joints.empty()) p.push_back("daemon.arm.joints: the ideal arm needs joint names");
    std::set<std::string> seen;
    for (const std::string& j : arm.joints) {
      if (j.empty()) p.push_back("daemon.arm.joints: a joint name is empty");
      if (!seen.insert(j).second) p.push_back("daemon.arm.joints: '" + j + "' appears twice");
    }
    if (!arm.initial_rad.empty() && arm.initial_rad.size() != arm.joints.size()) {
      p.push_back("daemon.arm.initial_rad: has " + std::to_string(arm.initial_rad.size()) +
                  " values for " + std::to_string(arm.joints.size()) + " joints");
    }
    for (double v : arm.initial_rad) {
      if (!std::isfinite(v)) p.push_back("daemon.arm.initial_rad: values must be finite");
    }
  } else if (arm.driver != "none" && arm.driver != "buses" && arm.driver != "robot") {
    p.push_back("daemon.arm.driver: '" + arm.driver + "' is not none, ideal, buses or robot");
  }
  if ((arm.driver == "robot") != (acquisition.source == "robot")) {
    p.push_back(
        "daemon.arm.driver: must be robot exactly when daemon.acquisition.source is robot (the "
        "robot owns the joints), got driver '" +
        arm.driver + "' with source '" + acquisition.source + "'");
  }
  if (acquisition.source == "replay") {
    if (acquisition.replay_scan.empty()) {
      p.push_back("daemon.acquisition.replay_scan: required when source is replay");
    } else if (!std::filesystem::exists(acquisition.replay_scan / "scan.yaml")) {
      p.push_back("daemon.acquisition.replay_scan: " + acquisition.replay_scan.string() +
                  " has no scan.yaml");
    }
  } else if (acquisition.source == "robot") {
    for (const std::string& problem : RobotProblems(*this)) p.push_back(problem);
  } else {
    p.push_back("daemon.acquisition.source: '" + acquisition.source +
                "' is not available in this build (available: replay, robot)");
  }
  auto method = [&](const std::string& key, const std::string& value,
                    const std::vector<std::string>& available) {
    if (std::find(available.begin(), available.end(), value) == available.end()) {
      p.push_back("daemon.processing." + key + ": '" + value +
                  "' is not available in this build (available: " + Join(available) + ")");
    }
  };
  method("depth", processing.depth, available_depth);
  method("handle", processing.handle, available_handle);
  method("objects", processing.objects, available_objects);
  if (!available_pixel.empty()) {
    method("object_at_pixel", processing.object_at_pixel, available_pixel);
  }
  if (!processing.objects_depth.empty()) {
    method("objects_depth", processing.objects_depth, available_depth);
  }
  if (!processing.segment_params.empty()) {
    try {
      ReadSegmentParamsFile(processing.segment_params.string());
    } catch (const std::exception& e) {
      p.push_back(std::string("daemon.processing.segment_params: ") + e.what());
    }
  }
  if (!processing.oneclick_params.empty()) {
    try {
      ReadOneClickOptionsFile(processing.oneclick_params.string());
    } catch (const std::exception& e) {
      p.push_back(std::string("daemon.processing.oneclick_params: ") + e.what());
    }
  }
  if (domain_id && (*domain_id < 0 || *domain_id > 232)) {
    p.push_back("dds.domain_id: must be in [0, 232], got " + std::to_string(*domain_id));
  }
  if (frame_id.empty()) p.push_back("dds.frame_id: must not be empty");
  return p;
}

}  // namespace armeye::daemon
