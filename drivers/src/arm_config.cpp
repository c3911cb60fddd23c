// Reading the acquisition sections of a configuration file (arm.hpp lists them).
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>

#include "armeye/core/geometry.hpp"
#include "armeye/core/text.hpp"
#include "armeye/drivers/arm.hpp"

namespace armeye {

namespace {

constexpr double kRadPerDeg = 3.14159265358979323846 / 180.0;

class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  void Problem(const std::string& key, const std::string& what) {
    problems_.push_back(OneLine(key + ": " + what));
  }
  bool ok() const { return problems_.empty(); }
  void ThrowIfProblems() const {
    if (problems_.empty()) return;
    std::string all;
    for (const std::string& p : problems_) all += (all.empty() ? "" : "; ") + p;
    throw std::runtime_error(file_ + ": " + all);
  }

  void CheckKeys(const YAML::Node& n, const std::string& key,
                 const std::set<std::string>& allowed) {
    if (!n.IsMap()) return;
    for (const auto& kv : n) {
      const std::string k = kv.first.as<std::string>();
      if (!allowed.count(k)) Problem(key + "." + k, "unknown key");
    }
  }

  bool Map(const YAML::Node& n, const std::string& key) {
    if (n && !n.IsMap()) {
      Problem(key, "must be a mapping");
      return false;
    }
    return static_cast<bool>(n);
  }

  template <typename T>
  T Get(const YAML::Node& parent, const std::string& name, const std::string& key, T def,
        bool required = false) {
    const YAML::Node n = parent[name];
    if (!n) {
      if (required) Problem(Join(key, name), "missing");
      return def;
    }
    try {
      return n.as<T>();
    } catch (const YAML::Exception&) {
      Problem(Join(key, name), "wrong type");
      return def;
    }
  }

  double Number(const YAML::Node& parent, const std::string& name, const std::string& key,
                double def, bool required = false) {
    const double v = Get<double>(parent, name, key, def, required);
    if (!std::isfinite(v)) Problem(Join(key, name), "must be a finite number");
    return v;
  }

  /// An angle (or angular rate) given as <base>_deg<suffix> or <base>_rad<suffix>, in radians.
  double Angle(const YAML::Node& parent, const std::string& base, const std::string& suffix,
               const std::string& key, double def_rad, bool required = false) {
    const std::string deg = base + "_deg" + suffix, rad = base + "_rad" + suffix;
    if (parent[deg] && parent[rad]) Problem(Join(key, deg), "give either " + deg + " or " + rad);
    if (parent[deg]) return Number(parent, deg, key, 0.0) * kRadPerDeg;
    if (parent[rad]) return Number(parent, rad, key, 0.0);
    if (required) Problem(Join(key, deg), "missing (or " + rad + ")");
    return def_rad;
  }

  Eigen::Vector3d Vec3(const YAML::Node& n, const std::string& key) {
    std::vector<double> v;
    try {
      v = n.as<std::vector<double>>();
    } catch (const YAML::Exception&) {
      Problem(key, "must be a list of 3 numbers");
      return Eigen::Vector3d::Zero();
    }
    if (v.size() != 3) {
      Problem(key, "must be a list of 3 numbers, got " + std::to_string(v.size()));
      return Eigen::Vector3d::Zero();
    }
    const Eigen::Vector3d r(v[0], v[1], v[2]);
    if (!r.allFinite()) Problem(key, "must be finite");
    return r;
  }

  /// A rigid transform: 16 row-major numbers, or {position_m, rpy_deg | rpy_rad | look_at_m}.
  /// rpy = roll, pitch, yaw about the fixed x, y, z axes: R = Rz(yaw) Ry(pitch) Rx(roll).
  Eigen::Isometry3d Pose(const YAML::Node& n, const std::string& key) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    if (n.IsSequence()) {
      std::vector<double> v;
      try {
        v = n.as<std::vector<double>>();
      } catch (const YAML::Exception&) {
        Problem(key, "must be 16 numbers or a mapping");
        return T;
      }
      std::string why;
      if (!RigidFromRowMajor(v, &T, &why)) Problem(key, why);
      return T;
    }
    if (!n.IsMap()) {
      Problem(key, "must be 16 numbers or {position_m, rpy_deg | look_at_m}");
      return T;
    }
    CheckKeys(n, key, {"position_m", "rpy_deg", "rpy_rad", "look_at_m", "yaw_deg", "yaw_rad"});
    if (n["position_m"]) T.translation() = Vec3(n["position_m"], key + ".position_m");
    const int given = (n["rpy_deg"] ? 1 : 0) + (n["rpy_rad"] ? 1 : 0) + (n["look_at_m"] ? 1 : 0) +
                      (n["yaw_deg"] ? 1 : 0) + (n["yaw_rad"] ? 1 : 0);
    if (given > 1) Problem(key, "give one of rpy_deg, rpy_rad, yaw_deg, yaw_rad, look_at_m");
    if (n["look_at_m"]) {
      const Eigen::Vector3d at = Vec3(n["look_at_m"], key + ".look_at_m");
      try {
        T = LookAt(T.translation(), at);
      } catch (const std::exception& e) {
        Problem(key + ".look_at_m", e.what());
      }
    } else if (n["rpy_deg"] || n["rpy_rad"]) {
      const bool deg = static_cast<bool>(n["rpy_deg"]);
      Eigen::Vector3d rpy =
          Vec3(n[deg ? "rpy_deg" : "rpy_rad"], key + (deg ? ".rpy_deg" : ".rpy_rad"));
      if (deg) rpy *= kRadPerDeg;
      T.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                    Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                    Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                       .toRotationMatrix();
    } else if (n["yaw_deg"] || n["yaw_rad"]) {
      const double yaw = Angle(n, "yaw", "", key, 0.0);
      T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    }
    return T;
  }

  static std::string Join(const std::string& key, const std::string& name) {
    return key.empty() ? name : key + "." + name;
  }

 private:
  std::string file_;
  std::vector<std::string> problems_;
};

YAML::Node LoadYaml(const std::filesystem::path& file) {
  try {
    return YAML::LoadFile(file.string());
  } catch (const YAML::BadFile&) {
    throw std::runtime_error(file.string() + ": cannot read the configuration file");
  } catch (const YAML::Exception& e) {
    std::ostringstream s;
    s << file.string() << ": line " << e.mark.line + 1 << ": " << OneLine(e.msg);
    throw std::runtime_error(s.str());
  }
}

}  // namespace

RobotConfig LoadRobotConfig(const std::filesystem::path& file, const RobotOverrides& overrides) {
  const YAML::Node root = LoadYaml(file);
  Reader r(file.string());
  RobotConfig c;
  c.file = file;
  if (!root.IsMap()) throw std::runtime_error(file.string() + ": not a YAML mapping");
  const std::filesystem::path base_dir = file.parent_path();
  if (const YAML::Node robot = root["robot"]; robot && robot.IsMap())
    c.robot_name = r.Get<std::string>(robot, "name", "robot", "");

  // joints: names and limits (the bus keys are the joint drivers').
  std::vector<std::string> names;
  const YAML::Node joints = root["joints"];
  if (!joints || !joints.IsSequence() || joints.size() == 0) {
    r.Problem("joints", "missing or not a list of joints");
  } else {
    for (std::size_t i = 0; i < joints.size(); ++i) {
      const std::string key = "joints[" + std::to_string(i) + "]";
      const YAML::Node j = joints[i];
      if (!j.IsMap()) {
        r.Problem(key, "must be a mapping");
        continue;
      }
      names.push_back(r.Get<std::string>(j, "name", key, "", true));
      JointLimits l;
      l.min_position = r.Number(j, "min_rad", key, 0.0, true);
      l.max_position = r.Number(j, "max_rad", key, 0.0, true);
      l.max_velocity = r.Number(j, "max_velocity_rad_s", key, 0.0, true);
      l.max_acceleration = r.Number(j, "max_acceleration_rad_s2", key, 0.0, true);
      std::string why;
      if (r.ok() && !l.IsValid(&why)) r.Problem(key, why);
      c.limits.push_back(l);
    }
  }

  // kinematics
  const YAML::Node kin = root["kinematics"];
  DhConvention convention = DhConvention::kStandard;
  std::vector<DhJoint> rows;
  Eigen::Isometry3d T_base_link0 = Eigen::Isometry3d::Identity();
  if (!kin || !kin.IsMap()) {
    r.Problem("kinematics", "missing or not a mapping");
  } else {
    r.CheckKeys(kin, "kinematics", {"convention", "T_base_link0", "chain", "ik"});
    const std::string conv = r.Get<std::string>(kin, "convention", "kinematics", "standard");
    if (conv == "modified") {
      convention = DhConvention::kModified;
    } else if (conv != "standard") {
      r.Problem("kinematics.convention", "must be standard or modified, got '" + conv + "'");
    }
    if (kin["T_base_link0"]) T_base_link0 = r.Pose(kin["T_base_link0"], "kinematics.T_base_link0");
    const YAML::Node chain = kin["chain"];
    if (!chain || !chain.IsSequence()) {
      r.Problem("kinematics.chain", "missing or not a list of DH rows");
    } else {
      if (chain.size() != names.size())
        r.Problem("kinematics.chain", "has " + std::to_string(chain.size()) + " rows for " +
                                          std::to_string(names.size()) + " joints");
      for (std::size_t i = 0; i < chain.size(); ++i) {
        const std::string key = "kinematics.chain[" + std::to_string(i) + "]";
        const YAML::Node row = chain[i];
        if (!row.IsMap()) {
          r.Problem(key, "must be a mapping");
          continue;
        }
        r.CheckKeys(row, key,
                    {"joint", "type", "a_m", "d_m", "alpha_deg", "alpha_rad", "theta_offset_deg",
                     "theta_offset_rad"});
        DhJoint j;
        j.name = r.Get<std::string>(row, "joint", key, "", true);
        if (i < names.size() && j.name != names[i])
          r.Problem(key + ".joint", "is '" + j.name + "' but joints[" + std::to_string(i) +
                                        "] is '" + names[i] +
                                        "' (the chain follows the order of the joint list)");
        const std::string type = r.Get<std::string>(row, "type", key, "revolute");
        if (type == "prismatic") {
          j.prismatic = true;
        } else if (type != "revolute") {
          r.Problem(key + ".type", "must be revolute or prismatic");
        }
        j.a_m = r.Number(row, "a_m", key, 0.0);
        j.d_m = r.Number(row, "d_m", key, 0.0);
        j.alpha_rad = r.Angle(row, "alpha", "", key, 0.0);
        j.theta_offset_rad = r.Angle(row, "theta_offset", "", key, 0.0);
        if (i < c.limits.size()) j.limits = c.limits[i];
        rows.push_back(j);
      }
    }
    if (const YAML::Node ik = kin["ik"]; r.Map(ik, "kinematics.ik")) {
      r.CheckKeys(
          ik, "kinematics.ik",
          {"max_iterations", "position_tolerance_m", "orientation_tolerance_deg",
           "orientation_tolerance_rad", "orientation_weight_m", "max_step_deg", "max_step_rad"});
      IkOptions& o = c.scanner.ik;
      o.max_iterations = r.Get<int>(ik, "max_iterations", "kinematics.ik", o.max_iterations);
      o.position_tolerance_m =
          r.Number(ik, "position_tolerance_m", "kinematics.ik", o.position_tolerance_m);
      o.orientation_tolerance_rad =
          r.Angle(ik, "orientation_tolerance", "", "kinematics.ik", o.orientation_tolerance_rad);
      o.orientation_weight_m =
          r.Number(ik, "orientation_weight_m", "kinematics.ik", o.orientation_weight_m);
      o.max_step_rad = r.Angle(ik, "max_step", "", "kinematics.ik", o.max_step_rad);
    }
  }

  // camera
  Eigen::Isometry3d T_flange_camera = Eigen::Isometry3d::Identity();
  const YAML::Node cam = root["camera"];
  std::optional<PinholeCamera> intrinsics;
  if (!cam || !cam.IsMap()) {
    r.Problem("camera", "missing or not a mapping");
  } else {
    r.CheckKeys(
        cam, "camera",
        {"type", "T_flange_camera", "intrinsics", "device", "pixel_format", "fps", "buffers"});
    const std::string type = r.Get<std::string>(cam, "type", "camera", "sim");
    if (type == "v4l2") {
      c.camera_type = RobotConfig::CameraType::kV4l2;
    } else if (type != "sim") {
      r.Problem("camera.type", "must be sim or v4l2, got '" + type + "'");
    }
    if (!cam["T_flange_camera"])
      r.Problem("camera.T_flange_camera", "missing (the hand-eye transform)");
    else
      T_flange_camera = r.Pose(cam["T_flange_camera"], "camera.T_flange_camera");
    if (const YAML::Node in = cam["intrinsics"]; r.Map(in, "camera.intrinsics")) {
      r.CheckKeys(in, "camera.intrinsics",
                  {"width", "height", "fx", "fy", "cx", "cy", "distortion"});
      PinholeCamera pc;
      pc.width = r.Get<int>(in, "width", "camera.intrinsics", 0, true);
      pc.height = r.Get<int>(in, "height", "camera.intrinsics", 0, true);
      pc.fx = r.Number(in, "fx", "camera.intrinsics", 0.0, true);
      pc.fy = r.Number(in, "fy", "camera.intrinsics", 0.0, true);
      pc.cx = r.Number(in, "cx", "camera.intrinsics", 0.0, true);
      pc.cy = r.Number(in, "cy", "camera.intrinsics", 0.0, true);
      const std::vector<double> d =
          r.Get<std::vector<double>>(in, "distortion", "camera.intrinsics", {});
      if (!d.empty() && d.size() != 5)
        r.Problem("camera.intrinsics.distortion", "must be 5 numbers (k1 k2 p1 p2 k3)");
      for (std::size_t i = 0; i < d.size() && i < 5; ++i) pc.distortion[i] = d[i];
      std::string why;
      if (!pc.IsValid(&why)) r.Problem("camera.intrinsics", why);
      intrinsics = pc;
    }
    c.v4l2.device = r.Get<std::string>(cam, "device", "camera", c.v4l2.device);
    c.v4l2.pixel_format = r.Get<std::string>(cam, "pixel_format", "camera", c.v4l2.pixel_format);
    c.v4l2.fps = r.Number(cam, "fps", "camera", c.v4l2.fps);
    c.v4l2.buffers = r.Get<int>(cam, "buffers", "camera", c.v4l2.buffers);
    if (c.camera_type == RobotConfig::CameraType::kV4l2) {
      if (!intrinsics) {
        r.Problem("camera.intrinsics", "missing (a V4L2 camera needs its calibration)");
      } else {
        c.v4l2.calibration = *intrinsics;
        std::string why;
        if (!c.v4l2.IsValid(&why)) r.Problem("camera", why);
      }
    }
  }
  c.sim_camera.camera = intrinsics;

  // control
  if (const YAML::Node ctl = root["control"]; r.Map(ctl, "control")) {
    r.CheckKeys(ctl, "control",
                {"rate_hz", "history_s", "max_following_error_deg", "max_following_error_rad",
                 "realtime_priority", "settle"});
    ControlOptions& o = c.control;
    o.rate_hz = r.Number(ctl, "rate_hz", "control", o.rate_hz);
    o.history_s = r.Number(ctl, "history_s", "control", o.history_s);
    o.max_following_error_rad =
        r.Angle(ctl, "max_following_error", "", "control", o.max_following_error_rad);
    o.realtime_priority = r.Get<int>(ctl, "realtime_priority", "control", o.realtime_priority);
    if (const YAML::Node st = ctl["settle"]; r.Map(st, "control.settle")) {
      r.CheckKeys(st, "control.settle",
                  {"position_tolerance_deg", "position_tolerance_rad", "velocity_tolerance_deg_s",
                   "velocity_tolerance_rad_s", "cycles"});
      o.settle.position_tolerance_rad =
          r.Angle(st, "position_tolerance", "", "control.settle", o.settle.position_tolerance_rad);
      o.settle.velocity_tolerance_rad_s = r.Angle(st, "velocity_tolerance", "_s", "control.settle",
                                                  o.settle.velocity_tolerance_rad_s);
      o.settle.cycles = r.Get<int>(st, "cycles", "control.settle", o.settle.cycles);
    }
  }

  // scanner
  const YAML::Node sc = root["scanner"];
  if (!sc || !sc.IsMap()) {
    r.Problem("scanner", "missing or not a mapping (it holds the scan target)");
  } else {
    r.CheckKeys(
        sc, "scanner",
        {"poses", "spacing_m", "reference", "direction_base", "target", "settle_timeout_s",
         "capture_timeout_s", "max_stamp_offset_s", "max_capture_velocity_deg_s",
         "max_capture_velocity_rad_s", "max_orientation_error_deg", "max_orientation_error_rad",
         "max_joint_step_deg", "max_joint_step_rad", "depth_unit_m", "ik_seed_deg", "ik_seed_rad"});
    c.line.poses = r.Get<int>(sc, "poses", "scanner", c.line.poses);
    c.line.spacing_m = r.Number(sc, "spacing_m", "scanner", c.line.spacing_m);
    if (sc["reference"]) {
      const std::string ref = r.Get<std::string>(sc, "reference", "scanner", "middle");
      if (ref == "middle") {
        c.line.reference = -1;
      } else {
        c.line.reference = r.Get<int>(sc, "reference", "scanner", -1);
      }
    }
    if (sc["direction_base"])
      c.line.direction_base = r.Vec3(sc["direction_base"], "scanner.direction_base");
    if (!sc["target"])
      r.Problem("scanner.target", "missing (the reference camera pose in the base frame)");
    else
      c.target.T_base_camera = r.Pose(sc["target"], "scanner.target");
    ScannerOptions& o = c.scanner;
    o.settle_timeout_s = r.Number(sc, "settle_timeout_s", "scanner", o.settle_timeout_s);
    o.capture_timeout_s = r.Number(sc, "capture_timeout_s", "scanner", o.capture_timeout_s);
    o.max_stamp_offset_s = r.Number(sc, "max_stamp_offset_s", "scanner", o.max_stamp_offset_s);
    o.max_capture_velocity_rad_s =
        r.Angle(sc, "max_capture_velocity", "_s", "scanner", o.max_capture_velocity_rad_s);
    o.max_orientation_error_rad =
        r.Angle(sc, "max_orientation_error", "", "scanner", o.max_orientation_error_rad);
    o.max_joint_step_rad = r.Angle(sc, "max_joint_step", "", "scanner", o.max_joint_step_rad);
    o.depth_unit_m = r.Number(sc, "depth_unit_m", "scanner", o.depth_unit_m);
    if (sc["ik_seed_deg"] || sc["ik_seed_rad"]) {
      const bool deg = static_cast<bool>(sc["ik_seed_deg"]);
      o.ik_seed_rad =
          r.Get<std::vector<double>>(sc, deg ? "ik_seed_deg" : "ik_seed_rad", "scanner", {});
      if (deg)
        for (double& q : o.ik_seed_rad) q *= kRadPerDeg;
      if (o.ik_seed_rad.size() != names.size())
        r.Problem(deg ? "scanner.ik_seed_deg" : "scanner.ik_seed_rad",
                  "must have one entry per joint (" + std::to_string(names.size()) + ")");
    }
    c.control.settle.timeout_s = o.settle_timeout_s;
  }

  // simulation (spawn_drives and drives belong to the joint drivers)
  if (const YAML::Node sim = root["simulation"]; r.Map(sim, "simulation")) {
    c.ideal_joints = r.Get<bool>(sim, "ideal_joints", "simulation", false);
    if (sim["ideal_initial_deg"] || sim["ideal_initial_rad"]) {
      const bool deg = static_cast<bool>(sim["ideal_initial_deg"]);
      c.initial_rad = r.Get<std::vector<double>>(
          sim, deg ? "ideal_initial_deg" : "ideal_initial_rad", "simulation", {});
      if (deg)
        for (double& q : c.initial_rad) q *= kRadPerDeg;
      if (c.initial_rad.size() != names.size())
        r.Problem("simulation.ideal_initial_deg", "must have one entry per joint");
    }
    const std::string scene = r.Get<std::string>(sim, "scene", "simulation", "");
    if (!scene.empty()) {
      c.scene_file = scene;
      if (c.scene_file.is_relative()) c.scene_file = base_dir / c.scene_file;
    }
    if (const YAML::Node p = sim["scene_placement"]) {
      if (p.IsScalar()) {
        if (p.as<std::string>() != "align_reference")
          r.Problem("simulation.scene_placement", "must be align_reference or a pose");
      } else {
        c.align_scene_to_target = false;
        c.T_base_scene = r.Pose(p, "simulation.scene_placement");
      }
    }
    if (const YAML::Node sc2 = sim["camera"]; r.Map(sc2, "simulation.camera")) {
      r.CheckKeys(
          sc2, "simulation.camera",
          {"fps", "sensor_noise", "projector", "threads", "fail_after_frames", "fault_file"});
      SimCameraOptions& o = c.sim_camera;
      o.fps = r.Number(sc2, "fps", "simulation.camera", o.fps);
      o.sensor_noise = r.Get<bool>(sc2, "sensor_noise", "simulation.camera", o.sensor_noise);
      o.projector = r.Get<bool>(sc2, "projector", "simulation.camera", o.projector);
      o.threads = r.Get<int>(sc2, "threads", "simulation.camera", o.threads);
      o.fail_after_frames =
          r.Get<int>(sc2, "fail_after_frames", "simulation.camera", o.fail_after_frames);
      o.fault_file = r.Get<std::string>(sc2, "fault_file", "simulation.camera", o.fault_file);
    }
  }
  if (!overrides.scene_file.empty()) c.scene_file = overrides.scene_file;
  if (overrides.ideal_joints) c.ideal_joints = *overrides.ideal_joints;
  if (c.camera_type == RobotConfig::CameraType::kSim && c.scene_file.empty())
    r.Problem("simulation.scene", "missing: camera.type sim renders a scene (or pass --scene)");

  r.ThrowIfProblems();
  std::string why;
  if (!c.control.IsValid(&why)) r.Problem("control", why);
  if (!c.scanner.IsValid(&why)) r.Problem("scanner", why);
  if (!c.line.IsValid(&why)) r.Problem("scanner", why);
  if (!c.sim_camera.IsValid(&why)) r.Problem("simulation.camera", why);
  r.ThrowIfProblems();
  try {
    c.chain = KinematicChain(rows, convention, T_base_link0, T_flange_camera);
  } catch (const std::exception& e) {
    throw std::runtime_error(file.string() + ": " + e.what());
  }
  return c;
}

}  // namespace armeye
