// armeye's DDS endpoints (Cyclone DDS), wire-compatible with ROS 2 (rmw_cyclonedds): topics
// "rt/<name>", type names "<pkg>::msg::dds_::<Type>_", keyless final types in XCDR1, the message
// layouts of ROS 2 Humble/Jazzy. A ROS 2 node subscribes to the daemon's topics and publishes
// requests with no bridge.
//
// QoS: every writer is reliable + transient-local (a late subscriber gets the latest sample, as a
// latched ROS topic), keep-last (1 for data, 16 for results); readers are best-effort + volatile
// unless stated, so they match any ROS publisher (reliable or best-effort).
//
// The domain is ROS_DOMAIN_ID (0 when unset). Network configuration comes from CYCLONEDDS_URI
// (configs/cyclonedds-loopback.xml for tests and the simulated default).
//
// Thread safety: each endpoint may be used from one thread at a time; different endpoints on one
// DdsNode may be used from different threads (Cyclone's API is thread-safe).
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "armeye/daemon/interface.hpp"
#include "armeye/drivers/status.hpp"

namespace armeye::daemon {

/// ROS_DOMAIN_ID, or 0 when unset. Throws std::runtime_error naming ROS_DOMAIN_ID when it is not
/// an integer in [0, 232] (232 is the largest domain whose ports fit in 16 bits).
int DomainIdFromEnvironment();

/// One DDS participant in a domain.
class DdsNode {
 public:
  /// Throws std::runtime_error "DDS domain <n>: <reason>" when the participant cannot be created
  /// (for example a CYCLONEDDS_URI naming a missing file or interface).
  explicit DdsNode(int domain_id);
  ~DdsNode();
  DdsNode(const DdsNode&) = delete;
  DdsNode& operator=(const DdsNode&) = delete;
  int domain_id() const { return domain_id_; }
  /// The Cyclone participant handle (dds_entity_t), for the endpoints.
  int handle() const { return participant_; }

 private:
  int domain_id_;
  int participant_;
};

/// The daemon's side: writers for everything it publishes, a reader for rt/armeye/scan_request.
class DaemonEndpoint {
 public:
  /// Throws std::runtime_error naming the topic when a topic, reader or writer cannot be created.
  explicit DaemonEndpoint(DdsNode& node);
  ~DaemonEndpoint();
  DaemonEndpoint(const DaemonEndpoint&) = delete;
  DaemonEndpoint& operator=(const DaemonEndpoint&) = delete;

  Status PublishStatus(const StatusReport& status);
  Status PublishJointStates(const JointStates& joints);
  Status PublishResult(const ScanResult& result);
  Status PublishHandles(const DetectionSet& handles);
  Status PublishObjectBoxes(const DetectionSet& objects);
  Status PublishObjects(const LabelledCloud& cloud);
  /// The RViz markers of the latest request (the handles or the objects, the other set empty).
  Status PublishMarkers(const DetectionSet& handles, const DetectionSet& objects);
  /// The requests that arrived since the last call; never blocks.
  std::vector<ScanRequest> TakeRequests();
  /// Blocks up to timeout_s until a request is available (or returns at once when one is).
  bool WaitForRequest(double timeout_s);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// What a client (armeye request, a test, a planner written in C++) receives.
struct ClientSample {
  enum class Kind { kResult, kHandles, kObjectBoxes, kObjects, kStatus } kind;
  ScanResult result;
  DetectionSet detections;  ///< kHandles and kObjectBoxes
  LabelledCloud cloud;      ///< kObjects
  StatusReport status;
};

/// The client's side: a request writer and reliable readers of results, detections, the object
/// cloud and the status.
class ClientEndpoint {
 public:
  explicit ClientEndpoint(DdsNode& node);
  ~ClientEndpoint();
  ClientEndpoint(const ClientEndpoint&) = delete;
  ClientEndpoint& operator=(const ClientEndpoint&) = delete;

  /// Waits until a daemon reads rt/armeye/scan_request and writes rt/armeye/scan_result,
  /// rt/armeye/handles and rt/armeye/objects to this client. False on timeout.
  bool WaitForDaemon(double timeout_s);
  Status Send(const ScanRequest& request);
  /// Waits up to timeout_s for samples and returns what arrived (possibly nothing).
  std::vector<ClientSample> Poll(double timeout_s);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A subscriber to any of the interface's topics, giving each sample as JSON (`armeye listen`).
/// Readers are best-effort + volatile (they match every writer) unless `latched`, which asks
/// for transient-local data so that the latest sample of each topic arrives at once.
class TopicListener {
 public:
  /// Throws std::runtime_error naming the topic when a reader cannot be created.
  TopicListener(DdsNode& node, const std::vector<TopicInfo>& topics, bool latched = true);
  ~TopicListener();
  TopicListener(const TopicListener&) = delete;
  TopicListener& operator=(const TopicListener&) = delete;

  /// Waits up to timeout_s; returns (dds topic name, sample as JSON) in arrival order per topic.
  std::vector<std::pair<std::string, nlohmann::json>> Poll(double timeout_s);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace armeye::daemon
