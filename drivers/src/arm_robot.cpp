#include <chrono>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "armeye/drivers/arm.hpp"
#include "armeye/drivers/arm_clock.hpp"
#include "armeye/drivers/arm_ideal_bus.hpp"
#include "armeye/drivers/joints_factory.hpp"
#include "armeye/sim/scene.hpp"

namespace armeye {

struct Robot::BusHandle {
  std::unique_ptr<IdealJointBus> ideal;
  ArmBus arm;  // CANopen / Modbus joints, and the simulated drives process when spawned
  JointBus* get() { return ideal ? ideal.get() : arm.joints.get(); }
};

Robot::Robot(RobotConfig config) : config_(std::move(config)) {
  if (config_.camera_type == RobotConfig::CameraType::kSim) {
    scene_ = sim::LoadSceneFile(config_.scene_file);
    T_base_scene_ = config_.align_scene_to_target
                        ? AlignSceneReference(*scene_, config_.target.T_base_camera)
                        : config_.T_base_scene;
  }
}

Robot::~Robot() {
  Stop();
}

Status Robot::Start(const StartOptions& options) {
  if (started_) return Status::Ok();
  auto fail = [&](const std::string& what, const Status& st) {
    Stop();
    return Status::Error(what + st.message());
  };
  bus_ = std::make_unique<BusHandle>();
  if (config_.ideal_joints) {
    std::vector<double> initial = config_.initial_rad;
    if (initial.empty()) initial = config_.scanner.ik_seed_rad;
    bus_->ideal = std::make_unique<IdealJointBus>(config_.chain.names(), config_.limits, initial);
  } else {
    // The joint drivers read their own sections of the same file (and spawn the simulated
    // drives when simulation.spawn_drives is set).
    const std::string path = config_.file.string();
    BusConfig bus_config;
    try {
      bus_config = LoadBusConfig(path);
    } catch (const std::exception& e) {
      bus_.reset();
      return Status::Error(e.what());
    }
    SimDrivesProcess::Options o;
    o.armeye_path = config_.armeye_executable;
    if (Status st = StartArmBus(path, &bus_config, o, &bus_->arm); !st) {
      bus_.reset();
      return Status::Error("joints: " + st.message());
    }
  }
  joints_ = bus_->get();
  if (!joints_) return fail("joints: no joint bus was created", Status());
  if (joints_->names() != config_.chain.names())
    return fail("joints: the bus joints differ from kinematics.chain", Status());
  if (Status st = joints_->Open(); !st) return fail("joints: open: ", st);
  if (options.reset_drive_faults) {
    if (Status st = joints_->ResetFaults(); !st) return fail("joints: fault reset: ", st);
  }
  if (Status st = joints_->Enable(); !st) return fail("joints: enable: ", st);
  try {
    control_ = std::make_unique<ControlLoop>(joints_, config_.limits, config_.control);
  } catch (const std::exception& e) {
    return fail(std::string("control: ") + e.what(), Status());
  }
  if (Status st = control_->Start(); !st) return fail("", st);
  started_ = true;  // from here Stop() undoes everything

  if (Status st = OpenCamera(); !st) return fail("", st);
  return Status::Ok();
}

Status Robot::OpenCamera() {
  try {
    if (config_.camera_type == RobotConfig::CameraType::kV4l2) {
      camera_ = MakeV4l2Camera(config_.v4l2);
    } else {
      SimCameraOptions o = config_.sim_camera;
      o.T_base_scene = T_base_scene_;
      ControlLoop* control = control_.get();
      const KinematicChain* chain = &config_.chain;
      const double max_offset_s = config_.scanner.capture_timeout_s;
      CameraPoseSource pose = [control, chain, max_offset_s](std::int64_t stamp_ns,
                                                             Eigen::Isometry3d* T) {
        // The exposure instant must be covered by a reading: wait for the cycle after it.
        const std::int64_t give_up =
            MonotonicNowNs() + static_cast<std::int64_t>(max_offset_s * 1e9);
        JointSample latest;
        while (control->Latest(&latest) && latest.stamp_ns < stamp_ns && MonotonicNowNs() < give_up)
          std::this_thread::sleep_for(std::chrono::microseconds(500));
        JointSample s;
        if (!control->Nearest(stamp_ns, &s)) return Status::Error("no joint readings");
        *T = chain->Forward(s.position_rad);
        return Status::Ok();
      };
      camera_ = MakeSimCamera(*scene_, std::move(pose), o);
    }
  } catch (const std::exception& e) {
    camera_.reset();
    return Status::Error(std::string("camera: ") + e.what());
  }
  if (Status st = camera_->Open(); !st) {
    camera_.reset();
    return st;
  }
  return Status::Ok();
}

Status Robot::SetScene(sim::Scene scene, const std::optional<Eigen::Isometry3d>& T_base_scene) {
  if (config_.camera_type != RobotConfig::CameraType::kSim) {
    return Status::Error("camera: a scene can only be set for the simulated camera");
  }
  std::string error;
  if (!scene.IsValid(&error)) return Status::Error("scene '" + scene.name + "': " + error);
  scene_ = std::move(scene);
  T_base_scene_ =
      T_base_scene ? *T_base_scene : AlignSceneReference(*scene_, config_.target.T_base_camera);
  if (!started_) return Status::Ok();
  if (camera_) camera_->Close();
  camera_.reset();
  return OpenCamera();
}

void Robot::Stop() {
  if (camera_) camera_->Close();
  camera_.reset();
  if (control_) control_->Stop();
  control_.reset();
  if (joints_) {
    joints_->Disable();
    joints_->Close();
  }
  joints_ = nullptr;
  bus_.reset();
  started_ = false;
}

ScanPlan Robot::Plan() const {
  ScanPlan plan = PlanLineScan(config_.target.T_base_camera, config_.line);
  plan.name = config_.robot_name.empty() ? "scan" : config_.robot_name;
  if (scene_) plan.name += "-" + scene_->name;
  return plan;
}

ScanResult Robot::Scan(const std::filesystem::path& out_dir, const std::atomic<bool>* cancel,
                       Scanner::ProgressCallback progress, const std::optional<ScanPlan>& plan) {
  if (!started_ || !control_ || !camera_) {
    ScanResult r;
    r.status = Status::Error("robot not started");
    r.dir = out_dir;
    return r;
  }
  Scanner scanner(config_.chain, *control_, *camera_, config_.scanner);
  return scanner.Acquire(plan ? *plan : Plan(), out_dir, cancel, std::move(progress));
}

}  // namespace armeye
