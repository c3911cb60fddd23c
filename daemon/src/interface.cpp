#include "armeye/daemon/interface.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>

namespace armeye::daemon {

const std::vector<TopicInfo>& Topics() {
  static const std::vector<TopicInfo> topics = {
      {kTopicHandles, "vision_msgs/msg/Detection3DArray",
       "vision_msgs::msg::dds_::Detection3DArray_", true},
      {kTopicObjects, "sensor_msgs/msg/PointCloud2", "sensor_msgs::msg::dds_::PointCloud2_", true},
      {kTopicObjectBoxes, "vision_msgs/msg/Detection3DArray",
       "vision_msgs::msg::dds_::Detection3DArray_", true},
      {kTopicMarkers, "visualization_msgs/msg/MarkerArray",
       "visualization_msgs::msg::dds_::MarkerArray_", true},
      {kTopicJointStates, "sensor_msgs/msg/JointState", "sensor_msgs::msg::dds_::JointState_",
       true},
      {kTopicStatus, "armeye_msgs/msg/Status", "armeye_msgs::msg::dds_::Status_", true},
      {kTopicScanRequest, "armeye_msgs/msg/ScanRequest", "armeye_msgs::msg::dds_::ScanRequest_",
       false},
      {kTopicScanResult, "armeye_msgs/msg/ScanResult", "armeye_msgs::msg::dds_::ScanResult_", true},
  };
  return topics;
}

std::optional<TopicInfo> FindTopic(const std::string& name) {
  std::string n = name;
  if (n.rfind("rt/", 0) == 0) n = n.substr(3);
  if (!n.empty() && n[0] == '/') n = n.substr(1);
  if (n.rfind("armeye/", 0) != 0) n = "armeye/" + n;
  for (const TopicInfo& t : Topics()) {
    if (t.dds_name == "rt/" + n) return t;
  }
  return std::nullopt;
}

std::string ModeName(int mode) {
  switch (mode) {
    case 0:
      return "DOOR_HANDLE";
    case 1:
      return "OBJECTS";
    case 2:
      return "OBJECT_AT_PIXEL";
    case 3:
      return "RECOVER";
    default:
      return "UNKNOWN(" + std::to_string(mode) + ")";
  }
}

std::string StatusName(int status) {
  switch (status) {
    case 0:
      return "OK";
    case 1:
      return "REJECTED";
    case 2:
      return "BUSY";
    case 3:
      return "FAILED";
    case 4:
      return "ABORTED";
    case 5:
      return "ACCEPTED";
    default:
      return "UNKNOWN(" + std::to_string(status) + ")";
  }
}

std::string StateName(LifecycleState state) {
  switch (state) {
    case LifecycleState::kUnconfigured:
      return "unconfigured";
    case LifecycleState::kInactive:
      return "inactive";
    case LifecycleState::kActive:
      return "active";
    case LifecycleState::kError:
      return "error";
    case LifecycleState::kFinalized:
      return "finalized";
  }
  return "unknown";
}

bool ValidateRequest(const ScanRequest& request, int image_width, int image_height,
                     std::string* error) {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (request.request_id.empty()) return fail("request_id is empty");
  if (request.request_id.size() > 128) {
    return fail("request_id is longer than 128 characters (" +
                std::to_string(request.request_id.size()) + ")");
  }
  const bool printable = std::all_of(request.request_id.begin(), request.request_id.end(),
                                     [](char c) { return c > 0x20 && c < 0x7f && c != '/'; });
  if (!printable) {
    return fail("request_id must be printable ASCII without spaces or '/'");
  }
  if (request.mode < 0 || request.mode > static_cast<int>(ScanMode::kRecover)) {
    return fail("mode " + std::to_string(request.mode) +
                " is not DOOR_HANDLE (0), OBJECTS (1), OBJECT_AT_PIXEL (2) or RECOVER (3)");
  }
  if (request.mode == static_cast<int>(ScanMode::kObjectAtPixel)) {
    if (request.seed_u < 0 || request.seed_v < 0 ||
        (image_width > 0 && request.seed_u >= image_width) ||
        (image_height > 0 && request.seed_v >= image_height)) {
      std::string why = "seed pixel (" + std::to_string(request.seed_u) + ", " +
                        std::to_string(request.seed_v) + ") is outside the image";
      if (image_width > 0 && image_height > 0) {
        why += " (" + std::to_string(image_width) + "x" + std::to_string(image_height) + ")";
      }
      return fail(why);
    }
  }
  return true;
}

namespace {

nlohmann::json TimingsToJson(const StageTimings& t) {
  return {{"queued_s", t.queued_s},
          {"acquisition_s", t.acquisition_s},
          {"reconstruction_s", t.reconstruction_s},
          {"processing_s", t.processing_s},
          {"publication_s", t.publication_s},
          {"total_s", t.total_s}};
}

nlohmann::json Vec(const Eigen::Vector3d& v) {
  return nlohmann::json::array({v.x(), v.y(), v.z()});
}

}  // namespace

nlohmann::json BoxToJson(const OrientedBox& box) {
  nlohmann::json axes = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) axes.push_back(Vec(box.axes.row(r).transpose()));
  return {{"center_base_m", Vec(box.center_m)}, {"axes_base", axes}, {"size_m", Vec(box.size_m)}};
}

nlohmann::json ToJson(const ScanRequest& r) {
  nlohmann::json j = {{"request_id", r.request_id}, {"mode", ModeName(r.mode)}};
  if (r.mode == static_cast<int>(ScanMode::kObjectAtPixel)) {
    j["seed_px"] = {r.seed_u, r.seed_v};
  }
  return j;
}

nlohmann::json ToJson(const ScanResult& r) {
  return {{"request_id", r.request_id},
          {"mode", ModeName(r.mode)},
          {"status", StatusName(static_cast<int>(r.status))},
          {"message", r.message},
          {"scan_dir", r.scan_path},
          {"handles", r.handles},
          {"objects", r.objects},
          {"timings", TimingsToJson(r.timings)}};
}

nlohmann::json ToJson(const StatusReport& s) {
  return {{"state", StateName(s.state)},
          {"fault", s.fault},
          {"busy", s.busy},
          {"current_request_id", s.current_request_id},
          {"queue_length", s.queue_length},
          {"requests",
           {{"received", s.requests_received},
            {"succeeded", s.requests_succeeded},
            {"failed", s.requests_failed},
            {"rejected", s.requests_rejected}}},
          {"scans_saved", s.scans_saved},
          {"scans_pruned", s.scans_pruned},
          {"faults", s.faults},
          {"last", TimingsToJson(s.last)},
          {"control_period_max_s", s.control_period_max_s},
          {"uptime_s", s.uptime_s}};
}

nlohmann::json ToJson(const DetectionSet& d) {
  nlohmann::json dets = nlohmann::json::array();
  for (const Detection& x : d.detections) {
    nlohmann::json j = BoxToJson(x.box);
    j["id"] = x.id;
    j["class_id"] = x.class_id;
    j["score"] = x.score;
    if (x.class_id != "door_handle") j["label"] = x.label;
    dets.push_back(j);
  }
  return {{"frame_id", d.frame_id}, {"detections", dets}};
}

nlohmann::json ToJson(const LabelledCloud& c) {
  std::map<std::uint32_t, std::size_t> counts;
  for (std::uint32_t l : c.cloud.label) ++counts[l];
  nlohmann::json labels = nlohmann::json::array();
  for (const auto& [l, n] : counts) labels.push_back({{"label", l}, {"points", n}});
  nlohmann::json j = {{"frame_id", c.frame_id}, {"points", c.cloud.size()}, {"labels", labels}};
  if (!c.cloud.empty()) {
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(INFINITY);
    Eigen::Vector3f hi = -lo;
    for (const Eigen::Vector3f& p : c.cloud.xyz_m) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    j["bounds_m"] = {{"min", Vec(lo.cast<double>())}, {"max", Vec(hi.cast<double>())}};
  }
  return j;
}

nlohmann::json ToJson(const JointStates& j) {
  return {
      {"name", j.names}, {"position_rad", j.position_rad}, {"velocity_rad_s", j.velocity_rad_s}};
}

std::int64_t RealtimeNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace armeye::daemon
