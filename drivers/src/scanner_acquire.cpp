#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "armeye/drivers/arm_clock.hpp"
#include "armeye/drivers/scanner.hpp"
#include "armeye/io/scan_io.hpp"

namespace armeye {

namespace {
constexpr double kDegPerRad = 57.29577951308232;
}  // namespace

Scanner::Scanner(const KinematicChain& chain, ControlLoop& control, Camera& camera,
                 ScannerOptions options)
    : chain_(chain), control_(control), camera_(camera), options_(std::move(options)) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument(why);
}

Status Scanner::SolvePlan(const ScanPlan& plan, const std::vector<double>& seed,
                          std::vector<std::vector<double>>* q_out,
                          std::vector<double>* orientation_error) const {
  q_out->clear();
  orientation_error->clear();
  std::vector<double> q = seed;
  for (std::size_t i = 0; i < plan.T_base_camera.size(); ++i) {
    const IkResult r = chain_.InverseKinematics(plan.T_base_camera[i], q, options_.ik);
    std::ostringstream where;
    where << "pose " << i + 1 << "/" << plan.T_base_camera.size() << " at ("
          << plan.T_base_camera[i].translation().transpose() << ") m";
    if (!r.ok()) {
      std::ostringstream s;
      s << where.str() << " is unreachable: closest position " << r.position_error_m * 1e3
        << " mm off, orientation " << r.orientation_error_rad * kDegPerRad << " deg off";
      return Status::Error(s.str());
    }
    if (r.orientation_error_rad > options_.max_orientation_error_rad) {
      std::ostringstream s;
      s << where.str() << ": the arm reaches the position but not the orientation ("
        << r.orientation_error_rad * kDegPerRad << " deg off, limit "
        << options_.max_orientation_error_rad * kDegPerRad << " deg)";
      return Status::Error(s.str());
    }
    if (i > 0) {
      for (std::size_t j = 0; j < q.size(); ++j) {
        if (std::abs(r.q[j] - q[j]) > options_.max_joint_step_rad) {
          std::ostringstream s;
          s << where.str() << ": joint " << chain_.joints()[j].name << " would jump "
            << std::abs(r.q[j] - q[j]) << " rad from the previous pose (IK changed branch)";
          return Status::Error(s.str());
        }
      }
    }
    q = r.q;
    q_out->push_back(r.q);
    orientation_error->push_back(r.orientation_error_rad);
  }
  return Status::Ok();
}

ScanResult Scanner::Acquire(const ScanPlan& plan, const std::filesystem::path& out_dir,
                            const std::atomic<bool>* cancel, ProgressCallback progress) {
  const std::int64_t t0 = MonotonicNowNs();
  ScanResult result;
  result.dir = out_dir;
  result.frames_planned = static_cast<int>(plan.T_base_camera.size());
  const int n = result.frames_planned;
  auto report = [&](ScanProgress::Event e, int pose, const std::string& msg) {
    if (progress) progress({e, pose, n, msg});
  };
  std::optional<ScanFolderWriter> writer;
  auto finish = [&](Status st) {
    result.status = st;
    if (!st.ok()) {
      if (writer && !writer->scan().frames.empty()) {
        try {
          writer->MarkIncomplete(st.message());
        } catch (const std::exception& e) {
          result.status =
              Status::Error(st.message() + "; and marking the scan incomplete failed: " + e.what());
        }
      }
      report(ScanProgress::Event::kAborted, -1, result.status.message());
    } else {
      report(ScanProgress::Event::kDone, -1,
             std::to_string(result.frames_written) + " frames in " + out_dir.string());
    }
    result.timing = control_.timing();
    result.elapsed_s = static_cast<double>(MonotonicNowNs() - t0) * 1e-9;
    return result;
  };

  if (n == 0) return finish(Status::Error("scan plan has no poses"));
  if (plan.reference < 0 || plan.reference >= n)
    return finish(Status::Error("scan plan reference " + std::to_string(plan.reference) +
                                " is outside the " + std::to_string(n) + " poses"));
  if (Status f = control_.fault(); !f)
    return finish(Status::Error("arm is faulted: " + f.message()));

  JointSample now;
  if (!control_.Latest(&now)) return finish(Status::Error("no joint readings yet"));
  std::vector<std::vector<double>> goals;
  std::vector<double> orientation_error;
  if (!options_.ik_seed_rad.empty() && options_.ik_seed_rad.size() != chain_.size())
    return finish(Status::Error("scanner: ik seed has " +
                                std::to_string(options_.ik_seed_rad.size()) + " joints, the arm " +
                                std::to_string(chain_.size())));
  const std::vector<double>& seed =
      options_.ik_seed_rad.empty() ? now.position_rad : options_.ik_seed_rad;
  if (Status st = SolvePlan(plan, seed, &goals, &orientation_error); !st) return finish(st);
  report(ScanProgress::Event::kPlanned, -1,
         std::to_string(n) + " poses solved; camera " + camera_.description());

  Scan header;
  header.name = plan.name;
  header.source = "armeye scan: " + camera_.description();
  header.depth_unit_m = options_.depth_unit_m;
  header.camera = camera_.calibration();
  header.reference = plan.reference;
  try {
    writer.emplace(out_dir, header);
  } catch (const std::exception& e) {
    return finish(Status::Error(e.what()));
  }

  for (int i = 0; i < n; ++i) {
    const std::string pose = "pose " + std::to_string(i + 1) + "/" + std::to_string(n);
    if (cancel && cancel->load()) return finish(Status::Error("cancelled before " + pose));
    report(ScanProgress::Event::kMoving, i, "");
    const std::int64_t move_start = MonotonicNowNs();
    if (Status st = control_.MoveTo(goals[static_cast<std::size_t>(i)]); !st)
      return finish(Status::Error(pose + ": " + st.message()));
    std::int64_t settled_ns = 0;
    if (Status st = control_.WaitSettled(options_.settle_timeout_s, cancel, &settled_ns); !st)
      return finish(Status::Error(pose + ": " + st.message()));
    ScanFrameRecord rec;
    rec.pose = i;
    rec.move_s = static_cast<double>(MonotonicNowNs() - move_start) * 1e-9;
    rec.ik_orientation_error_rad = orientation_error[static_cast<std::size_t>(i)];
    rec.T_base_camera_planned = plan.T_base_camera[static_cast<std::size_t>(i)];
    report(ScanProgress::Event::kSettled, i, "");

    CameraFrame frame;
    if (Status st = camera_.Grab(settled_ns, options_.capture_timeout_s, &frame); !st)
      return finish(Status::Error(pose + ": capture: " + st.message()));
    if (frame.image.empty() || frame.image.cols != header.camera.width ||
        frame.image.rows != header.camera.height)
      return finish(Status::Error(
          pose + ": capture: the camera delivered a " + std::to_string(frame.image.cols) + "x" +
          std::to_string(frame.image.rows) + " image, expected " +
          std::to_string(header.camera.width) + "x" + std::to_string(header.camera.height)));
    // The exposure must be covered by readings: wait for the first cycle after the stamp.
    const std::int64_t wait_until =
        MonotonicNowNs() + static_cast<std::int64_t>(options_.capture_timeout_s * 1e9);
    JointSample latest;
    while (control_.Latest(&latest) && latest.stamp_ns <= frame.stamp_ns &&
           MonotonicNowNs() < wait_until)
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    JointSample js;
    std::int64_t offset_ns = 0;
    if (!control_.Nearest(frame.stamp_ns, &js, &offset_ns))
      return finish(Status::Error(pose + ": no encoder readings recorded"));
    if (std::abs(static_cast<double>(offset_ns)) * 1e-9 > options_.max_stamp_offset_s) {
      // A late control cycle (a loaded machine) leaves a gap around the exposure. That is harmless
      // when the readings on both sides show the arm at rest at the same place.
      JointSample before, after;
      bool at_rest = control_.Around(frame.stamp_ns, &before, &after);
      for (std::size_t j = 0; at_rest && j < before.position_rad.size(); ++j)
        at_rest = std::abs(after.position_rad[j] - before.position_rad[j]) <=
                      control_.options().settle.position_tolerance_rad &&
                  std::abs(before.velocity_rad_s[j]) <= options_.max_capture_velocity_rad_s &&
                  std::abs(after.velocity_rad_s[j]) <= options_.max_capture_velocity_rad_s;
      if (!at_rest) {
        std::ostringstream s;
        s << pose << ": the nearest encoder reading is " << offset_ns * 1e-6
          << " ms from the frame (limit " << options_.max_stamp_offset_s * 1e3
          << " ms) and the readings around it do not show the arm at rest: camera and encoder "
             "clocks disagree or the control cycle stalled";
        return finish(Status::Error(s.str()));
      }
    }
    if (Status f = control_.fault(); !f) return finish(Status::Error(pose + ": " + f.message()));
    for (std::size_t j = 0; j < js.velocity_rad_s.size(); ++j) {
      if (std::abs(js.velocity_rad_s[j]) > options_.max_capture_velocity_rad_s) {
        std::ostringstream s;
        s << pose << ": joint " << chain_.joints()[j].name << " moved during the exposure ("
          << js.velocity_rad_s[j] << " rad/s)";
        return finish(Status::Error(s.str()));
      }
    }
    rec.joints_rad = js.position_rad;
    rec.stamp_ns = frame.stamp_ns;
    rec.encoder_offset_ns = offset_ns;
    rec.T_base_camera = chain_.Forward(js.position_rad);

    ScanFrame sf;
    sf.image = frame.image;
    sf.T_base_camera = rec.T_base_camera;
    sf.joints_rad = js.position_rad;
    sf.stamp_ns = frame.stamp_ns;
    sf.gt_depth_m = frame.gt_depth_m;
    try {
      if (i == plan.reference) {
        if (!frame.appearance.empty()) writer->SetAppearance(frame.appearance);
        if (!frame.gt_labels.empty() || frame.gt_handle) {
          ScanGroundTruth gt;
          gt.labels = frame.gt_labels;
          gt.handle = frame.gt_handle;
          writer->SetGroundTruth(gt);
        }
      }
      writer->AppendFrame(sf);
    } catch (const std::exception& e) {
      return finish(Status::Error(pose + ": " + e.what()));
    }
    ++result.frames_written;
    result.frames.push_back(rec);
    report(ScanProgress::Event::kCaptured, i, "");
  }
  return finish(Status::Ok());
}

}  // namespace armeye
