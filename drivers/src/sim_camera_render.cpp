#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "armeye/drivers/arm_clock.hpp"
#include "armeye/drivers/sim_camera.hpp"
#include "armeye/sim/render.hpp"

namespace armeye {

namespace {

void SleepUntilNs(std::int64_t t_ns) {
  const std::int64_t now = MonotonicNowNs();
  if (t_ns > now) std::this_thread::sleep_for(std::chrono::nanoseconds(t_ns - now));
}

cv::Mat ToGray(const cv::Mat& m) {
  if (m.empty() || m.channels() == 1) return m;
  cv::Mat g;
  cv::cvtColor(m, g, cv::COLOR_BGR2GRAY);
  return g;
}

double Heading(const Eigen::Isometry3d& T) {
  const Eigen::Vector3d z = T.linear().col(2);
  return std::atan2(z.y(), z.x());
}

class SimCamera : public Camera {
 public:
  SimCamera(sim::Scene scene, CameraPoseSource pose, SimCameraOptions o)
      : scene_(std::move(scene)), pose_(std::move(pose)), o_(std::move(o)) {
    cal_ = o_.camera ? *o_.camera : scene_.sensor.camera;
    T_scene_base_ = o_.T_base_scene.inverse();
    period_ns_ = static_cast<std::int64_t>(1e9 / o_.fps);
  }

  Status Open() override {
    open_ = true;
    t0_ns_ = MonotonicNowNs();
    return Status::Ok();
  }

  Status Grab(std::int64_t not_before_ns, double timeout_s, CameraFrame* frame) override {
    if (!open_) return Status::Error("sim camera: not open");
    const std::int64_t deadline = MonotonicNowNs() + static_cast<std::int64_t>(timeout_s * 1e9);
    if (o_.fail_after_frames >= 0 && frames_ >= o_.fail_after_frames) {
      SleepUntilNs(deadline);
      std::ostringstream s;
      s << "sim camera: no frame within " << timeout_s << " s (stops after " << o_.fail_after_frames
        << " frames by configuration)";
      return Status::Error(s.str());
    }
    std::int64_t late_ns = 0;
    if (!o_.fault_file.empty()) {
      bool missing = false;
      if (Status st = ReadFaultFile(&missing, &late_ns); !st) return st;
      if (missing) {
        SleepUntilNs(deadline);
        std::ostringstream s;
        s << "sim camera: no frame within " << timeout_s << " s (fault injected by "
          << o_.fault_file << ")";
        return Status::Error(s.str());
      }
    }
    // The first exposure on the camera's clock at or after the request (and after the last one).
    std::int64_t t = std::max({not_before_ns + late_ns, MonotonicNowNs(), last_stamp_ns_ + 1});
    const std::int64_t k = (t - t0_ns_ + period_ns_ - 1) / period_ns_;
    const std::int64_t stamp = t0_ns_ + k * period_ns_;
    if (stamp > deadline) {
      std::ostringstream s;
      s << "sim camera: no frame within " << timeout_s << " s";
      return Status::Error(s.str());
    }
    SleepUntilNs(stamp);
    Eigen::Isometry3d T_base_camera;
    if (Status st = pose_(stamp, &T_base_camera); !st)
      return Status::Error("sim camera: pose at exposure: " + st.message());
    const Eigen::Isometry3d T_scene_camera = T_scene_base_ * T_base_camera;
    sim::RenderOptions ro;
    ro.projector_on = o_.projector;
    ro.want_image_without_pattern = o_.projector && scene_.projector.enabled;
    ro.sensor_noise = o_.sensor_noise;
    ro.noise_seed = static_cast<std::uint64_t>(frames_);
    ro.threads = o_.threads;
    sim::RenderedView v;
    try {
      v = sim::Render(scene_, cal_, T_scene_camera, ro);
    } catch (const std::exception& e) {
      return Status::Error(std::string("sim camera: render: ") + e.what());
    }
    *frame = CameraFrame();
    frame->image = ToGray(v.image);
    frame->stamp_ns = stamp;
    frame->sequence = static_cast<std::uint64_t>(k);
    frame->gt_depth_m = v.depth_m;
    frame->gt_labels = v.labels;
    if (!v.image_without_pattern.empty() && ro.want_image_without_pattern)
      frame->appearance = ToGray(v.image_without_pattern);
    frame->T_base_camera_rendered = T_base_camera;
    try {
      if (std::optional<HandleTruth> h = sim::ComputeHandleTruth(scene_, cal_, T_scene_camera)) {
        // Scene frame -> base frame: the box centre moves, its axes (rows) rotate.
        const Eigen::Matrix3d R = o_.T_base_scene.linear();
        h->box.center_m = o_.T_base_scene * h->box.center_m;
        h->box.axes = (R * h->box.axes.transpose()).transpose();
        frame->gt_handle = h;
      }
    } catch (const std::exception& e) {
      return Status::Error(std::string("sim camera: handle truth: ") + e.what());
    }
    last_stamp_ns_ = stamp;
    ++frames_;
    return Status::Ok();
  }

  void Close() override { open_ = false; }
  const PinholeCamera& calibration() const override { return cal_; }
  std::string description() const override {
    std::ostringstream s;
    s << "simulated camera " << cal_.width << "x" << cal_.height << " at " << o_.fps
      << " fps rendering scene '" << scene_.name << "'";
    return s.str();
  }

 private:
  /// SimCameraOptions::fault_file: "missing", "late <ms>" or nothing.
  Status ReadFaultFile(bool* missing, std::int64_t* late_ns) const {
    std::ifstream in(o_.fault_file);
    if (!in) return Status::Ok();  // no file: no fault
    std::string word;
    if (!(in >> word)) return Status::Ok();
    if (word == "missing") {
      *missing = true;
      return Status::Ok();
    }
    double ms = 0;
    if (word == "late" && in >> ms && std::isfinite(ms) && ms >= 0 && ms <= 60000) {
      *late_ns = static_cast<std::int64_t>(ms * 1e6);
      return Status::Ok();
    }
    return Status::Error("sim camera: fault file " + o_.fault_file + ": expected 'missing' or " +
                         "'late <ms>' (0..60000), got '" + word + "'");
  }
  sim::Scene scene_;
  CameraPoseSource pose_;
  SimCameraOptions o_;
  PinholeCamera cal_;
  Eigen::Isometry3d T_scene_base_;
  std::int64_t period_ns_ = 0, t0_ns_ = 0, last_stamp_ns_ = 0;
  int frames_ = 0;
  bool open_ = false;
};

}  // namespace

std::unique_ptr<Camera> MakeSimCamera(sim::Scene scene, CameraPoseSource pose,
                                      SimCameraOptions options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("sim camera: " + why);
  if (!scene.IsValid(&why))
    throw std::invalid_argument("sim camera: scene " + scene.name + ": " + why);
  if (!pose) throw std::invalid_argument("sim camera: no pose source");
  return std::make_unique<SimCamera>(std::move(scene), std::move(pose), std::move(options));
}

Eigen::Isometry3d AlignSceneReference(const sim::Scene& scene,
                                      const Eigen::Isometry3d& T_base_target) {
  const Eigen::Isometry3d& T_scene_ref = scene.trajectory.T_base_reference;
  const double yaw = Heading(T_base_target) - Heading(T_scene_ref);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = T_base_target.translation() - T.linear() * T_scene_ref.translation();
  return T;
}

}  // namespace armeye
