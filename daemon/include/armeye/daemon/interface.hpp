// armeyed's DDS interface in armeye's own terms: the topics, the request and result of a scan,
// the daemon's status, and what a scan produces (handle boxes, object boxes, the labelled object
// cloud, joint states).
//
// These are plain C++ values. armeye/daemon/dds.hpp turns them into ROS 2 messages on the wire
// (std_msgs, sensor_msgs, vision_msgs, visualization_msgs and armeye_msgs layouts) and back; a
// ROS 2 node reads the same topics with no bridge. Frames: everything 3-D is in the arm's base
// frame (z up), named by `frame_id` (default "base_link"). Times are CLOCK_REALTIME nanoseconds.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "armeye/core/cloud.hpp"

namespace armeye::daemon {

/// Topic names as ROS 2 spells them on DDS ("rt/" + the ROS topic name).
inline constexpr const char* kTopicHandles = "rt/armeye/handles";
inline constexpr const char* kTopicObjects = "rt/armeye/objects";
inline constexpr const char* kTopicObjectBoxes = "rt/armeye/object_boxes";
inline constexpr const char* kTopicMarkers = "rt/armeye/markers";
inline constexpr const char* kTopicJointStates = "rt/armeye/joint_states";
inline constexpr const char* kTopicStatus = "rt/armeye/status";
inline constexpr const char* kTopicScanRequest = "rt/armeye/scan_request";
inline constexpr const char* kTopicScanResult = "rt/armeye/scan_result";

/// One topic of the interface: its DDS name and the ROS 2 type on it.
struct TopicInfo {
  std::string dds_name;   ///< "rt/armeye/handles"
  std::string ros_type;   ///< "vision_msgs/msg/Detection3DArray"
  std::string dds_type;   ///< "vision_msgs::msg::dds_::Detection3DArray_"
  bool daemon_publishes;  ///< false for rt/armeye/scan_request
};

/// Every topic of the interface, in a fixed order.
const std::vector<TopicInfo>& Topics();
/// The topic named `name`, accepting "rt/armeye/x", "/armeye/x", "armeye/x" and "x".
std::optional<TopicInfo> FindTopic(const std::string& name);

/// What a scan request asks for (armeye_msgs/ScanRequest mode constants).
enum class ScanMode : std::uint8_t {
  kDoorHandle = 0,     ///< localize a door handle (thesis 2.3)
  kObjects = 1,        ///< segment every object (thesis chapter 3)
  kObjectAtPixel = 2,  ///< segment the object at a seed pixel (thesis chapter 4)
  kRecover = 3,        ///< leave the error state (reset drive faults, re-enable)
};
/// "DOOR_HANDLE", "OBJECTS", "OBJECT_AT_PIXEL", "RECOVER", or "UNKNOWN(<n>)".
std::string ModeName(int mode);

/// armeye_msgs/ScanResult status constants.
enum class ResultStatus : std::uint8_t {
  kOk = 0,        ///< the scan ran and its results are published
  kRejected = 1,  ///< malformed or out-of-range request; nothing ran
  kBusy = 2,      ///< the queue is full, or the daemon cannot take requests in its state
  kFailed = 3,    ///< the scan was taken (and saved) but processing failed
  kAborted = 4,   ///< acquisition stopped (fault, timeout, shutdown); what was taken is saved
  kAccepted = 5,  ///< queued; the final result follows
};
std::string StatusName(int status);

/// The lifecycle of ros2_control's hardware components (armeye_msgs/Status state constants).
enum class LifecycleState : std::uint8_t {
  kUnconfigured = 0,  ///< nothing open
  kInactive = 1,      ///< buses open, joint states read and published, no motion
  kActive = 2,        ///< drives enabled, motion (scans) allowed
  kError = 3,         ///< motion stopped, drives disabled, the fault published
  kFinalized = 4,     ///< shut down
};
std::string StateName(LifecycleState state);

/// A request as received. `mode` stays the raw byte so that out-of-range values can be reported.
struct ScanRequest {
  std::string request_id;
  int mode = 0;    ///< a ScanMode value when valid
  int seed_u = 0;  ///< reference-view pixel column, OBJECT_AT_PIXEL only
  int seed_v = 0;  ///< reference-view pixel row
  std::int64_t stamp_ns = 0;
};

/// Checks what can be checked without a scan: a non-empty request id of at most 128 printable
/// characters, a known mode, and for OBJECT_AT_PIXEL a seed inside the camera image when the
/// image size is known (width, height > 0). Returns false with one sentence in *error.
bool ValidateRequest(const ScanRequest& request, int image_width, int image_height,
                     std::string* error);

/// Seconds spent in each stage of one request (0 for stages that did not run).
struct StageTimings {
  double queued_s = 0.0;
  double acquisition_s = 0.0;
  double reconstruction_s = 0.0;
  double processing_s = 0.0;
  double publication_s = 0.0;
  double total_s = 0.0;
};

/// The answer to one request (armeye_msgs/ScanResult). Its stamp equals the header stamp of the
/// detections and cloud published for the same request, which is how clients pair them.
struct ScanResult {
  std::string request_id;
  int mode = 0;
  ResultStatus status = ResultStatus::kOk;
  std::string message;    ///< why, when status is not kOk; a summary otherwise
  std::string scan_path;  ///< saved scan folder, empty when none was taken
  std::uint32_t handles = 0;
  std::uint32_t objects = 0;
  StageTimings timings;
  std::int64_t stamp_ns = 0;
};

/// The daemon's health (armeye_msgs/Status), published periodically and on every change.
struct StatusReport {
  LifecycleState state = LifecycleState::kUnconfigured;
  std::string fault;  ///< the fault behind kError; empty otherwise
  bool busy = false;
  std::string current_request_id;
  std::uint32_t queue_length = 0;
  std::uint32_t requests_received = 0;
  std::uint32_t requests_succeeded = 0;
  std::uint32_t requests_failed = 0;
  std::uint32_t requests_rejected = 0;
  std::uint32_t scans_saved = 0;
  std::uint32_t scans_pruned = 0;
  std::uint32_t faults = 0;
  StageTimings last;  ///< timings of the last finished request
  double control_period_max_s = 0.0;
  double uptime_s = 0.0;
  std::int64_t stamp_ns = 0;
};

/// One detected box with a class ("door_handle", "object") and a confidence in [0, 1].
struct Detection {
  std::string id;        ///< "<request id>/<index>"
  std::string class_id;  ///< "door_handle" or "object"
  double score = 1.0;
  OrientedBox box;          ///< base frame; axes rows are the box axes
  std::uint32_t label = 0;  ///< object label in the cloud (0 for handles)
};

/// Detections of one request (vision_msgs/Detection3DArray).
struct DetectionSet {
  std::string frame_id = "base_link";
  std::int64_t stamp_ns = 0;
  std::vector<Detection> detections;
};

/// Labelled object points of one request (sensor_msgs/PointCloud2 with x, y, z float32,
/// rgb float32 (packed 0x00RRGGBB, as PCL) and label uint32).
struct LabelledCloud {
  std::string frame_id = "base_link";
  std::int64_t stamp_ns = 0;
  PointCloud cloud;  ///< rgb and label either empty or one per point
};

/// Joint readings (sensor_msgs/JointState): rad, rad/s; effort left empty.
struct JointStates {
  std::int64_t stamp_ns = 0;
  std::vector<std::string> names;
  std::vector<double> position_rad;
  std::vector<double> velocity_rad_s;
};

/// JSON forms used by `armeye listen --json` and `armeye request --json`.
nlohmann::json ToJson(const ScanRequest& r);
nlohmann::json ToJson(const ScanResult& r);
nlohmann::json ToJson(const StatusReport& s);
nlohmann::json ToJson(const DetectionSet& d);
/// The cloud as a summary: points, labels with counts, bounds (not every point).
nlohmann::json ToJson(const LabelledCloud& c);
nlohmann::json ToJson(const JointStates& j);
/// A handle or object box in the schema of gt/handle.json: center_base_m, axes_base, size_m.
nlohmann::json BoxToJson(const OrientedBox& box);

/// Now on CLOCK_REALTIME, nanoseconds.
std::int64_t RealtimeNowNs();

}  // namespace armeye::daemon
