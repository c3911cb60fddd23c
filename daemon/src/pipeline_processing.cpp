// The processing step: a depth method, then a handle method or an object method, chosen by name
// in the configuration. Each method is one function; the real perception methods register here
// as their libraries land. `ground_truth` methods use the scan's recorded truth (the simulator's
// depth, handle box and labels): they evaluate everything downstream with perfect inputs and
// test the daemon's request-to-publication path.
#include <algorithm>
#include <chrono>
#include <functional>
#include <map>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "armeye/core/camera.hpp"
#include "armeye/daemon/pipeline.hpp"
#include "armeye/io/image_io.hpp"
#include "armeye/io/json.hpp"
#include "armeye/io/ply.hpp"
#include "armeye/perception/depth.hpp"
#include "armeye/perception/handle.hpp"

namespace armeye::daemon {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// Reference-view depth in metres (CV_32F, NaN unknown) and the camera it is on (the scan's, or
/// its undistorted version).
using DepthFn = std::function<Status(const Scan&, cv::Mat* depth_m, PinholeCamera* camera)>;
/// The handle box (base frame) from the scan and the organized base-frame cloud of its depth.
using HandleFn = std::function<Status(const Scan&, const cv::Mat& points_base_m, Detection*)>;
/// A CV_16U label map of the reference view (0 background); for OBJECT_AT_PIXEL only the seeded
/// object's label is non-zero.
using ObjectFn =
    std::function<Status(const Scan&, const cv::Mat& depth_m, const ScanRequest&, cv::Mat*)>;

Status GroundTruthDepth(const Scan& scan, cv::Mat* depth_m, PinholeCamera* camera) {
  if (scan.ref().gt_depth_m.empty()) {
    return Status::Error("depth: ground_truth needs the reference frame's gt_depth");
  }
  *depth_m = scan.ref().gt_depth_m.clone();
  *camera = scan.camera;
  return Status::Ok();
}

/// ReconstructDepth (thesis 2.2 / appendix D) with its default options for `method`.
DepthFn Reconstruct(armeye::DepthMethod method) {
  return [method](const Scan& scan, cv::Mat* depth_m, PinholeCamera* camera) {
    DepthOptions options;
    options.method = method;
    try {
      DepthResult r = ReconstructDepth(scan, options);
      *depth_m = r.depth_m;
      *camera = r.camera;
      return Status::Ok();
    } catch (const std::invalid_argument& e) {
      return Status::Error(std::string("depth (") + ToString(method) + "): " + e.what());
    }
  };
}

/// FindHandle (thesis 2.3) with the thesis' parameters and the documented extensions.
Status ThesisHandle(const Scan& scan, const cv::Mat& points_base_m, Detection* out) {
  const HandleResult r = FindHandle(points_base_m, scan.ref().T_base_camera.translation());
  if (!r.found()) {
    return Status::Error(std::string("handle: ") + ToString(r.status) +
                         (r.detail.empty() ? "" : ": " + r.detail));
  }
  out->box = r.box;
  out->score = std::clamp(r.confidence.fill_fraction, 0.0, 1.0);
  return Status::Ok();
}

Status GroundTruthHandle(const Scan& scan, const cv::Mat&, Detection* out) {
  if (!scan.gt.handle) return Status::Error("handle: ground_truth needs gt/handle.json");
  if (!scan.gt.handle->found) return Status::Error("handle: the truth says no handle is in view");
  out->box = scan.gt.handle->box;
  out->score = 1.0;
  return Status::Ok();
}

Status GroundTruthObjects(const Scan& scan, const cv::Mat&, const ScanRequest& request,
                          cv::Mat* labels) {
  if (scan.gt.labels.empty()) return Status::Error("objects: ground_truth needs gt/labels.png");
  *labels = scan.gt.labels.clone();
  if (request.mode == static_cast<int>(ScanMode::kObjectAtPixel)) {
    const std::uint16_t seed = labels->at<std::uint16_t>(request.seed_v, request.seed_u);
    if (seed == 0) {
      return Status::Error("objects: the seed pixel (" + std::to_string(request.seed_u) + ", " +
                           std::to_string(request.seed_v) + ") is on the background");
    }
    cv::Mat only = (*labels == seed);
    labels->setTo(0);
    labels->setTo(seed, only);
  }
  return Status::Ok();
}

const std::map<std::string, DepthFn>& DepthMethods() {
  static const std::map<std::string, DepthFn> m = {
      {"ground_truth", GroundTruthDepth},
      {"fast", Reconstruct(armeye::DepthMethod::kFast)},
      {"thesis", Reconstruct(armeye::DepthMethod::kThesis)}};
  return m;
}
const std::map<std::string, HandleFn>& HandleMethods() {
  static const std::map<std::string, HandleFn> m = {{"ground_truth", GroundTruthHandle},
                                                    {"thesis", ThesisHandle}};
  return m;
}
const std::map<std::string, ObjectFn>& ObjectMethods() {
  static const std::map<std::string, ObjectFn> m = {{"ground_truth", GroundTruthObjects}};
  return m;
}

template <typename M>
std::vector<std::string> Names(const M& m) {
  std::vector<std::string> v;
  for (const auto& [k, f] : m) v.push_back(k);
  return v;
}

class StandardProcessing : public ProcessingStep {
 public:
  StandardProcessing(DepthFn depth, HandleFn handle, ObjectFn objects, std::string frame_id)
      : depth_(std::move(depth)),
        handle_(std::move(handle)),
        objects_(std::move(objects)),
        frame_id_(std::move(frame_id)) {}

  Status Process(const Scan& scan, const ScanRequest& request, const std::filesystem::path& out_dir,
                 const std::atomic<bool>& cancel, ProcessingOutput* out) override {
    try {
      return Run(scan, request, out_dir, cancel, out);
    } catch (const std::exception& e) {
      // A method or a writer threw: the daemon reports it and keeps going.
      return Status::Error(std::string("processing: ") + e.what());
    }
  }

 private:
  Status Run(const Scan& scan, const ScanRequest& request, const std::filesystem::path& out_dir,
             const std::atomic<bool>& cancel, ProcessingOutput* out) {
    std::filesystem::create_directories(out_dir);
    auto t0 = Clock::now();
    cv::Mat depth_m;
    PinholeCamera camera;
    if (Status s = depth_(scan, &depth_m, &camera); !s) return s;
    if (depth_m.type() != CV_32F || depth_m.size() != scan.camera.size()) {
      return Status::Error("depth: the method returned a map of the wrong size or type");
    }
    cv::Mat valid = (depth_m > 0.0f) & (depth_m < 1e30f);  // NaN compares false
    if (cv::countNonZero(valid) == 0) return Status::Error("depth: no valid pixels");
    WriteDepthPng(out_dir / "depth.png", depth_m, scan.depth_unit_m);
    WriteImage(out_dir / "depth_color.png", ColorizeDepth(depth_m));
    const cv::Mat points = DepthToPointsBase(depth_m, camera, scan.ref().T_base_camera);
    out->reconstruction_s = Since(t0);
    if (cancel) return Status::Error("cancelled after reconstruction");

    t0 = Clock::now();
    const std::string prefix = request.request_id + "/";
    if (request.mode == static_cast<int>(ScanMode::kDoorHandle)) {
      Detection handle;
      if (Status s = handle_(scan, points, &handle); !s) return s;
      handle.id = prefix + "0";
      handle.class_id = "door_handle";
      out->handles.push_back(handle);
      HandleTruth json;
      json.found = true;
      json.box = handle.box;
      WriteJsonFile(out_dir / "handle.json", HandleToJson(json));
      const Eigen::Vector3d c = handle.box.center_m;
      out->summary = "handle at (" + std::to_string(c.x()) + ", " + std::to_string(c.y()) + ", " +
                     std::to_string(c.z()) + ") m";
    } else {
      cv::Mat labels;
      if (Status s = objects_(scan, depth_m, request, &labels); !s) return s;
      if (labels.type() != CV_16U || labels.size() != scan.camera.size()) {
        return Status::Error("objects: the method returned labels of the wrong size or type");
      }
      WriteImage(out_dir / "labels.png", labels);
      cv::Mat object_mask = (labels > 0) & valid;
      out->objects_cloud =
          OrganizedToCloud(points, scan.ReferenceAppearance(), labels, object_mask);
      std::map<std::uint32_t, std::vector<Eigen::Vector3f>> by_label;
      for (std::size_t i = 0; i < out->objects_cloud.size(); ++i) {
        by_label[out->objects_cloud.label[i]].push_back(out->objects_cloud.xyz_m[i]);
      }
      for (const auto& [label, pts] : by_label) {
        Detection d;
        d.id = prefix + std::to_string(label);
        d.class_id = "object";
        d.label = label;
        d.box = PrincipalBox(pts);
        d.score = 1.0;
        out->objects.push_back(d);
      }
      if (out->objects.empty()) return Status::Error("objects: no object with valid depth");
      WritePly(out_dir / "objects.ply", out->objects_cloud);
      out->summary = std::to_string(out->objects.size()) + " object(s), " +
                     std::to_string(out->objects_cloud.size()) + " points";
    }
    out->processing_s = Since(t0);
    return Status::Ok();
  }

  DepthFn depth_;
  HandleFn handle_;
  ObjectFn objects_;
  std::string frame_id_;
};

}  // namespace

std::vector<std::string> AvailableDepthMethods() {
  return Names(DepthMethods());
}
std::vector<std::string> AvailableHandleMethods() {
  return Names(HandleMethods());
}
std::vector<std::string> AvailableObjectMethods() {
  return Names(ObjectMethods());
}

std::unique_ptr<ProcessingStep> MakeProcessing(const ProcessingConfig& config,
                                               const std::string& frame_id) {
  const auto d = DepthMethods().find(config.depth);
  if (d == DepthMethods().end()) {
    throw std::invalid_argument("daemon.processing.depth: unknown method '" + config.depth + "'");
  }
  const auto h = HandleMethods().find(config.handle);
  if (h == HandleMethods().end()) {
    throw std::invalid_argument("daemon.processing.handle: unknown method '" + config.handle + "'");
  }
  const auto o = ObjectMethods().find(config.objects);
  if (o == ObjectMethods().end()) {
    throw std::invalid_argument("daemon.processing.objects: unknown method '" + config.objects +
                                "'");
  }
  return std::make_unique<StandardProcessing>(d->second, h->second, o->second, frame_id);
}

OrientedBox PrincipalBox(const std::vector<Eigen::Vector3f>& points_m) {
  OrientedBox box;
  if (points_m.empty()) return box;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& p : points_m) mean += p.cast<double>();
  mean /= static_cast<double>(points_m.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3f& p : points_m) {
    const Eigen::Vector3d d = p.cast<double>() - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  // Eigenvalues ascend: largest direction first.
  Eigen::Matrix3d axes;
  axes.row(0) = eig.eigenvectors().col(2).transpose();
  axes.row(1) = eig.eigenvectors().col(1).transpose();
  axes.row(2) = axes.row(0).cross(axes.row(1)).normalized();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  for (const Eigen::Vector3f& p : points_m) {
    const Eigen::Vector3d q = axes * (p.cast<double>() - mean);
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  box.axes = axes;
  box.size_m = hi - lo;
  box.center_m = mean + axes.transpose() * (0.5 * (lo + hi));
  return box;
}

}  // namespace armeye::daemon
