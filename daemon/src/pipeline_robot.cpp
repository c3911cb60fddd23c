// Acquisition source robot: the drivers' Robot (arm.hpp) as the daemon's joint bus and as its
// acquisition step (contracts in pipeline.hpp).
#include <cmath>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>

#include "armeye/daemon/pipeline.hpp"
#include "armeye/drivers/arm.hpp"
#include "armeye/sim/scene.hpp"

namespace armeye::daemon {
namespace {

Eigen::Vector3d Vec(const std::array<double, 3>& a) {
  return {a[0], a[1], a[2]};
}

/// One request mode's view, resolved: the scene (simulated camera), where it sits, and the plan.
struct View {
  std::string key;  ///< "door_handle" or "objects" (config key)
  std::optional<sim::Scene> scene;
  std::optional<Eigen::Isometry3d> T_base_scene;  ///< unset: aligned to the target
  ScanPlan plan;
};

/// Resolves a view against the robot configuration. Throws std::runtime_error naming the key.
View ResolveView(const std::string& key, const RobotViewConfig& c, const RobotConfig& robot) {
  const std::string prefix = "daemon.acquisition.views." + key;
  View v;
  v.key = key;
  if (robot.camera_type == RobotConfig::CameraType::kSim) {
    const std::filesystem::path file = c.scene.empty() ? robot.scene_file : c.scene;
    try {
      v.scene = sim::LoadSceneFile(file);
    } catch (const std::exception& e) {
      throw std::runtime_error(prefix + ".scene: " + e.what());
    }
  } else if (!c.scene.empty() || c.scene_position_m) {
    throw std::runtime_error(prefix + ": scene and scene_placement need camera.type sim");
  }
  Eigen::Isometry3d target = robot.target.T_base_camera;
  if (c.target_position_m.has_value() != c.target_look_at_m.has_value()) {
    throw std::runtime_error(prefix + ".target: needs both position_m and look_at_m");
  }
  if (c.target_position_m) {
    try {
      target = LookAt(Vec(*c.target_position_m), Vec(*c.target_look_at_m));
    } catch (const std::exception& e) {
      throw std::runtime_error(prefix + ".target: " + e.what());
    }
  }
  LineScanOptions line = robot.line;
  if (c.direction_base) line.direction_base = Vec(*c.direction_base);
  try {
    v.plan = PlanLineScan(target, line);
  } catch (const std::exception& e) {
    throw std::runtime_error(prefix + ".direction_base: " + e.what());
  }
  if (c.scene_position_m) {
    if (!std::isfinite(c.scene_yaw_deg)) {
      throw std::runtime_error(prefix + ".scene_placement.yaw_deg: must be finite");
    }
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(c.scene_yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ())
                     .toRotationMatrix();
    T.translation() = Vec(*c.scene_position_m);
    v.T_base_scene = T;
  } else if (robot.camera_type == RobotConfig::CameraType::kSim && c.scene.empty() &&
             !robot.align_scene_to_target) {
    v.T_base_scene = robot.T_base_scene;  // the file's own scene at the file's own placement
  }
  v.plan.name = (robot.robot_name.empty() ? "scan" : robot.robot_name) +
                (v.scene ? "-" + v.scene->name : std::string());
  return v;
}

/// The robot and the bookkeeping that lets the control thread (JointBus calls) and the worker
/// (scans) share it: lifecycle changes and reads under `mu`; a scan runs outside it with
/// `scanning` set, and a stop requested meanwhile waits for the scan's end. A stop runs outside
/// `mu` with `stopping` set (on the `stopper` thread when the control thread asked for it): a
/// robot whose drives died takes seconds to stop (every command times out), and the daemon's
/// control loop must keep publishing its status and feeding the watchdog meanwhile.
struct SharedRobot {
  explicit SharedRobot(RobotConfig config) : robot(std::move(config)) {}
  ~SharedRobot() { JoinStopper(); }
  void JoinStopper() {
    if (stopper.joinable()) stopper.join();
  }
  /// Stops the robot on the calling thread, outside `mu` (`lock` holds it on entry and exit).
  void StopUnlocked(std::unique_lock<std::mutex>& lock) {
    stopping = true;
    lock.unlock();
    robot.Stop();
    lock.lock();
    stopping = false;
  }
  Robot robot;
  std::vector<View> views;  // [0] door handle, [1] objects
  int current_view = -1;    // the view whose scene the camera renders
  std::mutex mu;
  bool scanning = false;
  bool stop_pending = false;
  bool stopping = false;  // robot.Stop() (or a restart) is running; nobody else touches `robot`
  bool reset_faults_on_start = false;  // set by ResetFaults, taken by the next restart
  std::thread stopper;
};

class RobotJointBus : public JointBus {
 public:
  explicit RobotJointBus(std::shared_ptr<SharedRobot> r)
      : r_(std::move(r)), names_(r_->robot.config().chain.names()) {}
  std::size_t size() const override { return names_.size(); }
  const std::vector<std::string>& names() const override { return names_; }
  Status Open() override { return Status::Ok(); }
  Status Enable() override {
    r_->JoinStopper();
    std::unique_lock<std::mutex> lock(r_->mu);
    if (r_->scanning || r_->stopping) {
      return Status::Error("robot: still stopping after the last fault; retry");
    }
    r_->stop_pending = false;
    const bool reset_faults = std::exchange(r_->reset_faults_on_start, false);
    if (r_->robot.started() && r_->robot.control().fault().ok()) return Status::Ok();
    // A faulted robot restarts from scratch (the simulated drives too), outside `mu` with
    // `stopping` set so that Read keeps answering (nothing) meanwhile.
    r_->stopping = true;
    lock.unlock();
    r_->robot.Stop();
    Robot::StartOptions options;
    options.reset_drive_faults = reset_faults;
    const Status started = r_->robot.Start(options);
    lock.lock();
    r_->stopping = false;
    r_->current_view = -1;
    if (!started) return Status::Error("robot: " + started.message());
    return Status::Ok();
  }
  Status Disable() override {
    std::unique_lock<std::mutex> lock(r_->mu);
    if (r_->scanning) {
      r_->stop_pending = true;  // the daemon cancelled the scan; it stops the robot on return
      return Status::Ok();
    }
    if (r_->stopping || !r_->robot.started()) return Status::Ok();
    // The control loop's fault already held the joints; the stop runs beside the daemon's loop.
    r_->stopping = true;
    lock.unlock();
    r_->JoinStopper();  // a previous stop has finished (stopping was false)
    SharedRobot* r = r_.get();
    r_->stopper = std::thread([r] {
      r->robot.Stop();
      std::lock_guard<std::mutex> l(r->mu);
      r->stopping = false;
    });
    return Status::Ok();
  }
  /// The drives' faults are cleared by the restart of the next Enable (RECOVER = ResetFaults,
  /// Enable): a drive in CiA 402 fault or with its Modbus fault bit set is reset once opened.
  Status ResetFaults() override {
    std::lock_guard<std::mutex> lock(r_->mu);
    r_->reset_faults_on_start = true;
    return Status::Ok();
  }
  Status Read(std::vector<JointState>* states) override {
    std::lock_guard<std::mutex> lock(r_->mu);
    states->clear();
    if (r_->stopping || !r_->robot.started()) return Status::Ok();
    if (Status f = r_->robot.control().fault(); !f) return Status::Error("robot: " + f.message());
    JointSample s;
    if (!r_->robot.control().Latest(&s)) return Status::Ok();
    for (std::size_t i = 0; i < s.position_rad.size(); ++i) {
      JointState j;
      j.position_rad = s.position_rad[i];
      j.velocity_rad_s = i < s.velocity_rad_s.size() ? s.velocity_rad_s[i] : 0.0;
      j.enabled = true;
      j.stamp_ns = s.stamp_ns;
      states->push_back(j);
    }
    return Status::Ok();
  }
  Status Write(const std::vector<double>&) override {
    return Status::Error("robot: the robot's control thread commands the joints");
  }
  void Close() override {
    r_->JoinStopper();
    std::unique_lock<std::mutex> lock(r_->mu);
    if (r_->scanning) {
      r_->stop_pending = true;  // the worker stops the robot when its scan returns
    } else if (!r_->stopping) {
      r_->StopUnlocked(lock);
    }
  }

 private:
  std::shared_ptr<SharedRobot> r_;
  std::vector<std::string> names_;
};

class RobotAcquisition : public AcquisitionStep {
 public:
  explicit RobotAcquisition(std::shared_ptr<SharedRobot> r) : r_(std::move(r)) {
    const RobotConfig& c = r_->robot.config();
    if (c.sim_camera.camera) {
      size_ = {c.sim_camera.camera->width, c.sim_camera.camera->height};
    } else if (r_->views[0].scene) {
      size_ = {r_->views[0].scene->sensor.camera.width, r_->views[0].scene->sensor.camera.height};
    } else if (c.camera_type == RobotConfig::CameraType::kV4l2) {
      size_ = {c.v4l2.calibration.width, c.v4l2.calibration.height};
    }
  }

  Status Acquire(const ScanRequest& request, const std::filesystem::path& dir,
                 const std::atomic<bool>& cancel) override {
    {
      std::lock_guard<std::mutex> lock(r_->mu);
      if (r_->stopping || !r_->robot.started() || r_->stop_pending) {
        return Status::Error("robot: not running (the daemon is not active)");
      }
      if (Status f = r_->robot.control().fault(); !f) {
        return Status::Error("robot: " + f.message());
      }
      r_->scanning = true;
    }
    const int index = request.mode == static_cast<int>(ScanMode::kDoorHandle) ? 0 : 1;
    const View& view = r_->views[index];
    Status status = Status::Ok();
    armeye::ScanResult result;
    if (view.scene && r_->current_view != index) {
      status = r_->robot.SetScene(*view.scene, view.T_base_scene);
      if (status) r_->current_view = index;
    }
    if (status) {
      result = r_->robot.Scan(dir, &cancel, {}, view.plan);
      status = result.status;
    }
    {
      std::unique_lock<std::mutex> lock(r_->mu);
      r_->scanning = false;
      if (r_->stop_pending) {
        r_->stop_pending = false;
        r_->StopUnlocked(lock);
      }
    }
    if (!status) {
      return Status::Error("scan (" + view.key + "): " + status.message() + " (" +
                           std::to_string(result.frames_written) + " of " +
                           std::to_string(result.frames_planned) + " frames kept)");
    }
    return Status::Ok();
  }

  std::pair<int, int> ImageSize() const override { return size_; }

 private:
  std::shared_ptr<SharedRobot> r_;
  std::pair<int, int> size_{0, 0};
};

}  // namespace

RobotParts MakeRobotParts(const DaemonConfig& config, const std::string& armeye_executable) {
  RobotConfig rc = LoadRobotConfig(config.config_path, {});
  rc.armeye_executable = armeye_executable;
  std::vector<View> views = {ResolveView("door_handle", config.acquisition.door_view, rc),
                             ResolveView("objects", config.acquisition.objects_view, rc)};
  auto shared = std::make_shared<SharedRobot>(std::move(rc));
  shared->views = std::move(views);
  RobotParts parts;
  parts.arm = std::make_unique<RobotJointBus>(shared);
  parts.acquisition = std::make_unique<RobotAcquisition>(shared);
  return parts;
}

std::vector<std::string> RobotProblems(const DaemonConfig& config) {
  std::vector<std::string> p;
  RobotConfig rc;
  try {
    rc = LoadRobotConfig(config.config_path, {});
  } catch (const std::exception& e) {
    p.push_back(std::string("daemon.acquisition.source robot: ") + e.what());
    return p;
  }
  for (auto [key, view] : {std::pair{"door_handle", &config.acquisition.door_view},
                           std::pair{"objects", &config.acquisition.objects_view}}) {
    try {
      ResolveView(key, *view, rc);
    } catch (const std::exception& e) {
      p.push_back(e.what());
    }
  }
  return p;
}

}  // namespace armeye::daemon
