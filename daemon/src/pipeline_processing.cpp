// The processing step: a depth method, then a handle method or an object method, chosen by name
// in the configuration. Each method is one function: depth fast / thesis (ReconstructDepth),
// handle thesis (FindHandle), objects ch3 (Segment, thesis chapter 3). `ground_truth` methods use
// the scan's recorded truth (the simulator's depth, handle box and labels): they evaluate
// everything downstream with perfect inputs and test the daemon's request-to-publication path.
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
#include "armeye/io/segment_params_io.hpp"
#include "armeye/perception/depth.hpp"
#include "armeye/perception/handle.hpp"
#include "armeye/perception/handle_overlay.hpp"
#include "armeye/perception/segment.hpp"
#include "armeye/perception/segment_oneclick.hpp"

namespace armeye::daemon {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// The reference view's depth as a depth method gives it, on `camera` (the scan's, or its
/// undistorted version).
struct DepthMap {
  cv::Mat depth_m;     ///< CV_32F metres, NaN unknown
  cv::Mat confidence;  ///< CV_32F in [0, 1] per pixel; empty when the method has none (the truth)
  PinholeCamera camera;
};
using DepthFn = std::function<Status(const Scan&, DepthMap*)>;
/// The handle box (base frame) from the scan and the organized base-frame cloud of its depth (on
/// depth.camera; depth.confidence weighs the door fit as in `armeye handle`); *overlay may
/// receive a picture of the result for people (empty: none).
using HandleFn = std::function<Status(const Scan&, const DepthMap& depth,
                                      const cv::Mat& points_base_m, Detection*, cv::Mat* overlay)>;
/// A CV_16U label map of the reference view (0 background) from the depth (on depth.camera;
/// ch3 seeds only on confident depth, depth.confidence); for OBJECT_AT_PIXEL only the seeded
/// object's label is non-zero.
using ObjectFn =
    std::function<Status(const Scan&, const DepthMap& depth, const ScanRequest&, cv::Mat*)>;
/// Builds an object method from the processing configuration (ch3 reads its parameter file).
using ObjectFactory = std::function<ObjectFn(const ProcessingConfig&)>;

/// The reference appearance image on `camera` (undistorted when the depth method undistorted).
cv::Mat ReferenceImageOn(const Scan& scan, const PinholeCamera& camera) {
  cv::Mat image = scan.ReferenceAppearance();
  if (scan.camera.HasDistortion() && !camera.HasDistortion()) {
    image = scan.camera.UndistortImage(image);
  }
  return image;
}

/// Keeps only the label under the seed pixel; an error when the seed is on the background.
Status KeepSeededObject(const ScanRequest& request, const std::string& method, cv::Mat* labels) {
  const std::uint16_t seed = labels->at<std::uint16_t>(request.seed_v, request.seed_u);
  if (seed == 0) {
    return Status::Error("objects (" + method + "): the seed pixel (" +
                         std::to_string(request.seed_u) + ", " + std::to_string(request.seed_v) +
                         ") is on the background (no object there)");
  }
  cv::Mat only = (*labels == seed);
  labels->setTo(0);
  labels->setTo(seed, only);
  return Status::Ok();
}

Status GroundTruthDepth(const Scan& scan, DepthMap* out) {
  if (scan.ref().gt_depth_m.empty()) {
    return Status::Error("depth: ground_truth needs the reference frame's gt_depth");
  }
  out->depth_m = scan.ref().gt_depth_m.clone();
  out->confidence = cv::Mat();
  out->camera = scan.camera;
  return Status::Ok();
}

/// ReconstructDepth (thesis 2.2 / appendix D) with its default options for `method`.
DepthFn Reconstruct(armeye::DepthMethod method) {
  return [method](const Scan& scan, DepthMap* out) {
    DepthOptions options;
    options.method = method;
    try {
      DepthResult r = ReconstructDepth(scan, options);
      out->depth_m = r.depth_m;
      out->confidence = r.confidence;
      out->camera = r.camera;
      return Status::Ok();
    } catch (const std::invalid_argument& e) {
      return Status::Error(std::string("depth (") + ToString(method) + "): " + e.what());
    }
  };
}

/// FindHandle (thesis 2.3) with the thesis' parameters and the documented extensions, fed the
/// depth's confidence like `armeye handle`; the overlay is RenderHandleOverlay's (with the truth
/// in green when the scan has one).
Status ThesisHandle(const Scan& scan, const DepthMap& depth, const cv::Mat& points_base_m,
                    Detection* out, cv::Mat* overlay) {
  const PinholeCamera& camera = depth.camera;
  const HandleResult r = FindHandle(points_base_m, scan.ref().T_base_camera.translation(),
                                    HandleOptions{}, depth.confidence, &scan);
  std::optional<OrientedBox> truth;
  if (scan.gt.handle && scan.gt.handle->found) truth = scan.gt.handle->box;
  *overlay = RenderHandleOverlay(ReferenceImageOn(scan, camera), camera, scan.ref().T_base_camera,
                                 points_base_m, r, truth);
  if (!r.found()) {
    return Status::Error(std::string("handle: ") + ToString(r.status) +
                         (r.detail.empty() ? "" : ": " + r.detail));
  }
  out->box = r.box;
  out->score = std::clamp(r.confidence.fill_fraction, 0.0, 1.0);
  return Status::Ok();
}

Status GroundTruthHandle(const Scan& scan, const DepthMap&, const cv::Mat&, Detection* out,
                         cv::Mat*) {
  if (!scan.gt.handle) return Status::Error("handle: ground_truth needs gt/handle.json");
  if (!scan.gt.handle->found) return Status::Error("handle: the truth says no handle is in view");
  out->box = scan.gt.handle->box;
  out->score = 1.0;
  return Status::Ok();
}

Status GroundTruthObjects(const Scan& scan, const DepthMap&, const ScanRequest& request,
                          cv::Mat* labels) {
  if (scan.gt.labels.empty()) return Status::Error("objects: ground_truth needs gt/labels.png");
  *labels = scan.gt.labels.clone();
  if (request.mode == static_cast<int>(ScanMode::kObjectAtPixel)) {
    return KeepSeededObject(request, "ground_truth", labels);
  }
  return Status::Ok();
}

/// Segment (thesis chapter 3) of the reference view with `params`. As the OBJECT_AT_PIXEL method
/// "objects", it keeps the segmented object under the seed pixel.
ObjectFn Ch3Objects(const SegmentParams& params) {
  return [params](const Scan& scan, const DepthMap& depth, const ScanRequest& request,
                  cv::Mat* labels) {
    SegmentInput in;
    in.image = ReferenceImageOn(scan, depth.camera);
    in.depth_m = depth.depth_m;
    in.confidence = depth.confidence;  // empty for ground-truth depth
    in.camera = depth.camera;
    in.T_base_camera = scan.ref().T_base_camera;
    try {
      *labels = Segment(in, params).labels;
    } catch (const std::invalid_argument& e) {
      return Status::Error(std::string("objects (ch3): ") + e.what());
    }
    if (request.mode == static_cast<int>(ScanMode::kObjectAtPixel)) {
      return KeepSeededObject(request, "ch3", labels);
    }
    return Status::Ok();
  };
}

/// Colour of a label for the overlays (16 distinct colours, BGR).
cv::Scalar LabelColour(int label) {
  static const int kPalette[][3] = {
      {75, 25, 230},  {75, 180, 60},   {25, 225, 255}, {200, 130, 0},
      {48, 130, 245}, {180, 30, 145},  {240, 240, 70}, {230, 50, 240},
      {60, 245, 210}, {212, 190, 250}, {128, 128, 0},  {255, 190, 220},
      {40, 110, 170}, {200, 250, 255}, {0, 0, 128},    {195, 255, 170}};
  const int* c = kPalette[(label - 1) % 16];
  return cv::Scalar(c[0], c[1], c[2]);
}

/// The reference image with every object tinted, outlined and numbered by its label.
cv::Mat ObjectsOverlay(const cv::Mat& image, const cv::Mat& labels) {
  cv::Mat out;
  if (image.channels() == 1) {
    cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  } else {
    out = image.clone();
  }
  double max_label = 0.0;
  cv::minMaxLoc(labels, nullptr, &max_label);
  cv::Mat tint = out.clone();
  for (int l = 1; l <= static_cast<int>(max_label); ++l) tint.setTo(LabelColour(l), labels == l);
  cv::addWeighted(out, 0.5, tint, 0.5, 0.0, out);
  for (int l = 1; l <= static_cast<int>(max_label); ++l) {
    const cv::Mat mask = labels == l;
    if (cv::countNonZero(mask) == 0) continue;
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    cv::drawContours(out, contours, -1, LabelColour(l), 2);
    const cv::Rect box = cv::boundingRect(mask);
    const cv::Point at(box.x + box.width / 2 - 6, box.y + box.height / 2 + 6);
    cv::putText(out, std::to_string(l), at, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 3);
    cv::putText(out, std::to_string(l), at, cv::FONT_HERSHEY_SIMPLEX, 0.6, {255, 255, 255}, 1);
  }
  return out;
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
const std::map<std::string, ObjectFactory>& ObjectMethods();

/// SegmentAtPixel (thesis chapter 4, or its ch3 / bk2010 baselines) at the request's seed pixel:
/// label 1 = the object.
ObjectFn OneClickObject(OneClickOptions options) {
  return [options](const Scan& scan, const DepthMap& depth, const ScanRequest& request,
                   cv::Mat* labels) {
    SegmentInput in;
    in.image = ReferenceImageOn(scan, depth.camera);
    in.depth_m = depth.depth_m;
    in.confidence = depth.confidence;
    in.camera = depth.camera;
    in.T_base_camera = scan.ref().T_base_camera;
    const std::string name =
        std::string("object at pixel (") + OneClickMethodName(options.method) + ")";
    OneClickResult r;
    try {
      r = SegmentAtPixel(in, request.seed_u, request.seed_v, options);
    } catch (const std::invalid_argument& e) {
      return Status::Error(name + ": " + e.what());
    }
    if (r.outcome == OneClickOutcome::kFailed || r.pixels == 0) {
      return Status::Error(name + ": " + OneClickOutcomeName(r.outcome) +
                           (r.message.empty() ? "" : ": " + r.message));
    }
    *labels = cv::Mat::zeros(r.mask.size(), CV_16U);
    labels->setTo(1, r.mask);
    return Status::Ok();
  };
}

const std::map<std::string, ObjectFactory>& PixelMethods() {
  static const std::map<std::string, ObjectFactory> m = [] {
    std::map<std::string, ObjectFactory> methods;
    for (OneClickMethod method :
         {OneClickMethod::kChapter4, OneClickMethod::kChapter3, OneClickMethod::kBk2010}) {
      methods[OneClickMethodName(method)] = [method](const ProcessingConfig& c) {
        OneClickOptions o = ReadOneClickOptionsFile(c.oneclick_params.string());
        o.method = method;
        o.ch3 = ReadSegmentParamsFile(c.segment_params.string());
        return OneClickObject(o);
      };
    }
    // The OBJECTS method, keeping its object under the seed.
    methods["objects"] = [](const ProcessingConfig& c) { return ObjectMethods().at(c.objects)(c); };
    return methods;
  }();
  return m;
}

const std::map<std::string, ObjectFactory>& ObjectMethods() {
  static const std::map<std::string, ObjectFactory> m = {
      {"ground_truth", [](const ProcessingConfig&) { return ObjectFn(GroundTruthObjects); }},
      {"ch3", [](const ProcessingConfig& c) {
         return Ch3Objects(ReadSegmentParamsFile(c.segment_params.string()));
       }}};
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
  StandardProcessing(DepthFn depth, DepthFn objects_depth, HandleFn handle, ObjectFn objects,
                     ObjectFn pixel, std::string frame_id)
      : depth_(std::move(depth)),
        objects_depth_(std::move(objects_depth)),
        handle_(std::move(handle)),
        objects_(std::move(objects)),
        pixel_(std::move(pixel)),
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
    DepthMap depth;
    const bool door = request.mode == static_cast<int>(ScanMode::kDoorHandle);
    if (Status s = (door ? depth_ : objects_depth_)(scan, &depth); !s) return s;
    const cv::Mat& depth_m = depth.depth_m;
    const PinholeCamera& camera = depth.camera;
    if (depth_m.type() != CV_32F || depth_m.size() != scan.camera.size()) {
      return Status::Error("depth: the method returned a map of the wrong size or type");
    }
    if (!depth.confidence.empty() &&
        (depth.confidence.type() != CV_32F || depth.confidence.size() != depth_m.size())) {
      return Status::Error("depth: the method returned a confidence of the wrong size or type");
    }
    cv::Mat valid = (depth_m > 0.0f) & (depth_m < 1e30f);  // NaN compares false
    if (cv::countNonZero(valid) == 0) return Status::Error("depth: no valid pixels");
    WriteDepthPng(out_dir / "depth.png", depth_m, scan.depth_unit_m);
    WriteImage(out_dir / "depth_color.png", ColorizeDepth(depth_m));
    if (!depth.confidence.empty()) WriteConfidencePng(out_dir / "confidence.png", depth.confidence);
    const cv::Mat points = DepthToPointsBase(depth_m, camera, scan.ref().T_base_camera);
    out->reconstruction_s = Since(t0);
    if (cancel) return Status::Error("cancelled after reconstruction");

    t0 = Clock::now();
    const std::string prefix = request.request_id + "/";
    if (door) {
      Detection handle;
      cv::Mat overlay;
      const Status found = handle_(scan, depth, points, &handle, &overlay);
      if (!overlay.empty()) WriteImage(out_dir / "overlay.png", overlay);
      if (!found) return found;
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
      const bool at_pixel = request.mode == static_cast<int>(ScanMode::kObjectAtPixel);
      if (Status s = (at_pixel ? pixel_ : objects_)(scan, depth, request, &labels); !s) {
        return s;
      }
      if (labels.type() != CV_16U || labels.size() != scan.camera.size()) {
        return Status::Error("objects: the method returned labels of the wrong size or type");
      }
      WriteImage(out_dir / "labels.png", labels);
      WriteImage(out_dir / "overlay.png", ObjectsOverlay(ReferenceImageOn(scan, camera), labels));
      cv::Mat object_mask = (labels > 0) & valid;
      out->objects_cloud =
          OrganizedToCloud(points, ReferenceImageOn(scan, camera), labels, object_mask);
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
  DepthFn objects_depth_;
  HandleFn handle_;
  ObjectFn objects_;
  ObjectFn pixel_;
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
std::vector<std::string> AvailablePixelMethods() {
  return Names(PixelMethods());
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
  const std::string& objects_depth =
      config.objects_depth.empty() ? config.depth : config.objects_depth;
  const auto od = DepthMethods().find(objects_depth);
  if (od == DepthMethods().end()) {
    throw std::invalid_argument("daemon.processing.objects_depth: unknown method '" +
                                objects_depth + "'");
  }
  const auto px = PixelMethods().find(config.object_at_pixel);
  if (px == PixelMethods().end()) {
    throw std::invalid_argument("daemon.processing.object_at_pixel: unknown method '" +
                                config.object_at_pixel + "'");
  }
  return std::make_unique<StandardProcessing>(d->second, od->second, h->second, o->second(config),
                                              px->second(config), frame_id);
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
