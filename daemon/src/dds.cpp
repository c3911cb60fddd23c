#include "armeye/daemon/dds.hpp"

#include <chrono>
#include <cstdlib>
#include <functional>
#include <stdexcept>
#include <thread>

#include <dds/dds.h>

#include "dds_codec.hpp"

namespace armeye::daemon {
namespace {

using namespace dds_codec;

std::string DdsError(dds_return_t rc) {
  return dds_strretcode(rc);
}

/// Deletes a Cyclone entity (and its children) on destruction.
class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t e) : e_(e) {}
  ~Entity() {
    if (e_ > 0) dds_delete(e_);
  }
  Entity(Entity&& o) noexcept : e_(o.e_) { o.e_ = 0; }
  Entity& operator=(Entity&& o) noexcept {
    std::swap(e_, o.e_);
    return *this;
  }
  dds_entity_t get() const { return e_; }

 private:
  dds_entity_t e_ = 0;
};

struct Qos {
  dds_qos_t* q = dds_create_qos();
  ~Qos() { dds_delete_qos(q); }
};

void SetXcdr1(dds_qos_t* q) {
  const dds_data_representation_id_t xcdr1[] = {DDS_DATA_REPRESENTATION_XCDR1};
  dds_qset_data_representation(q, 1, xcdr1);
}

dds_entity_t MakeTopic(dds_entity_t participant, const char* name,
                       const dds_topic_descriptor_t* desc) {
  const dds_entity_t t = dds_create_topic(participant, desc, name, nullptr, nullptr);
  if (t < 0) throw std::runtime_error(std::string("DDS topic ") + name + ": " + DdsError(t));
  return t;
}

/// Reliable, transient-local, keep-last `depth`, XCDR1.
Entity MakeWriter(dds_entity_t participant, const char* name, const dds_topic_descriptor_t* desc,
                  int depth) {
  const dds_entity_t topic = MakeTopic(participant, name, desc);
  Qos qos;
  dds_qset_reliability(qos.q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(200));
  dds_qset_durability(qos.q, DDS_DURABILITY_TRANSIENT_LOCAL);
  dds_qset_history(qos.q, DDS_HISTORY_KEEP_LAST, depth);
  SetXcdr1(qos.q);
  const dds_entity_t w = dds_create_writer(participant, topic, qos.q, nullptr);
  if (w < 0) throw std::runtime_error(std::string("DDS writer ") + name + ": " + DdsError(w));
  return Entity(w);
}

enum class ReaderKind {
  kCompatible,  ///< best effort + volatile: matches every writer
  kReliable,    ///< reliable + volatile
  kLatched,     ///< reliable + transient-local: gets the writer's latest sample at once
};

Entity MakeReader(dds_entity_t participant, const char* name, const dds_topic_descriptor_t* desc,
                  ReaderKind kind, int depth) {
  const dds_entity_t topic = MakeTopic(participant, name, desc);
  Qos qos;
  if (kind == ReaderKind::kCompatible) {
    dds_qset_reliability(qos.q, DDS_RELIABILITY_BEST_EFFORT, 0);
  } else {
    dds_qset_reliability(qos.q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(200));
  }
  dds_qset_durability(qos.q, kind == ReaderKind::kLatched ? DDS_DURABILITY_TRANSIENT_LOCAL
                                                          : DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos.q, DDS_HISTORY_KEEP_LAST, depth);
  SetXcdr1(qos.q);
  const dds_entity_t r = dds_create_reader(participant, topic, qos.q, nullptr);
  if (r < 0) throw std::runtime_error(std::string("DDS reader ") + name + ": " + DdsError(r));
  return Entity(r);
}

template <typename T, typename Encode>
Status WriteSample(const Entity& writer, const dds_topic_descriptor_t* desc, const char* topic,
                   Encode&& encode) {
  OwnedSample<T> sample(desc);
  encode(sample.get());
  const dds_return_t rc = dds_write(writer.get(), sample.get());
  if (rc < 0) return Status::Error(std::string("DDS write ") + topic + ": " + DdsError(rc));
  return Status::Ok();
}

/// Takes every available valid sample of type T and hands each to f.
template <typename T, typename F>
void TakeAll(const Entity& reader, F&& f) {
  constexpr int kBatch = 16;
  for (;;) {
    void* samples[kBatch] = {nullptr};
    dds_sample_info_t infos[kBatch];
    const dds_return_t n = dds_take(reader.get(), samples, infos, kBatch, kBatch);
    if (n <= 0) return;
    for (int i = 0; i < n; ++i) {
      if (infos[i].valid_data) f(*static_cast<const T*>(samples[i]));
    }
    dds_return_loan(reader.get(), samples, n);
    if (n < kBatch) return;
  }
}

/// A waitset over the readers' data-available conditions.
class Waiter {
 public:
  explicit Waiter(dds_entity_t participant) : ws_(dds_create_waitset(participant)) {
    if (ws_.get() < 0) throw std::runtime_error("DDS waitset: " + DdsError(ws_.get()));
  }
  void Attach(const Entity& reader) {
    const dds_entity_t cond = dds_create_readcondition(reader.get(), DDS_ANY_STATE);
    if (cond < 0) throw std::runtime_error("DDS read condition: " + DdsError(cond));
    dds_waitset_attach(ws_.get(), cond, reader.get());
  }
  bool Wait(double timeout_s) {
    dds_attach_t triggered[8];
    const dds_return_t n =
        dds_waitset_wait(ws_.get(), triggered, 8, static_cast<dds_duration_t>(timeout_s * 1e9));
    return n > 0;
  }

 private:
  Entity ws_;
};

}  // namespace

int DomainIdFromEnvironment() {
  const char* env = std::getenv("ROS_DOMAIN_ID");
  if (env == nullptr || *env == '\0') return 0;
  char* end = nullptr;
  const long v = std::strtol(env, &end, 10);
  if (*end != '\0' || v < 0 || v > 232) {
    throw std::runtime_error(std::string("ROS_DOMAIN_ID: '") + env +
                             "' is not an integer in [0, 232]");
  }
  return static_cast<int>(v);
}

DdsNode::DdsNode(int domain_id) : domain_id_(domain_id) {
  participant_ = dds_create_participant(static_cast<dds_domainid_t>(domain_id), nullptr, nullptr);
  if (participant_ < 0) {
    throw std::runtime_error("DDS domain " + std::to_string(domain_id) + ": " +
                             DdsError(participant_) +
                             " (check CYCLONEDDS_URI and the network interface it names)");
  }
}

DdsNode::~DdsNode() {
  dds_delete(participant_);
}

// ---------------------------------------------------------------- daemon side

struct DaemonEndpoint::Impl {
  explicit Impl(dds_entity_t pp)
      : status(MakeWriter(pp, kTopicStatus, &armeye_msgs_msg_dds__Status__desc, 1)),
        joints(MakeWriter(pp, kTopicJointStates, &sensor_msgs_msg_dds__JointState__desc, 1)),
        result(MakeWriter(pp, kTopicScanResult, &armeye_msgs_msg_dds__ScanResult__desc, 16)),
        handles(MakeWriter(pp, kTopicHandles, &vision_msgs_msg_dds__Detection3DArray__desc, 1)),
        boxes(MakeWriter(pp, kTopicObjectBoxes, &vision_msgs_msg_dds__Detection3DArray__desc, 1)),
        objects(MakeWriter(pp, kTopicObjects, &sensor_msgs_msg_dds__PointCloud2__desc, 1)),
        markers(MakeWriter(pp, kTopicMarkers, &visualization_msgs_msg_dds__MarkerArray__desc, 1)),
        requests(MakeReader(pp, kTopicScanRequest, &armeye_msgs_msg_dds__ScanRequest__desc,
                            ReaderKind::kCompatible, 64)),
        waiter(pp) {
    waiter.Attach(requests);
  }
  Entity status, joints, result, handles, boxes, objects, markers, requests;
  Waiter waiter;
};

DaemonEndpoint::DaemonEndpoint(DdsNode& node) : impl_(std::make_unique<Impl>(node.handle())) {}
DaemonEndpoint::~DaemonEndpoint() = default;

Status DaemonEndpoint::PublishStatus(const StatusReport& s) {
  return WriteSample<armeye_msgs_msg_dds__Status_>(
      impl_->status, &armeye_msgs_msg_dds__Status__desc, kTopicStatus,
      [&](armeye_msgs_msg_dds__Status_* m) { EncodeStatus(s, m); });
}

Status DaemonEndpoint::PublishJointStates(const JointStates& j) {
  return WriteSample<sensor_msgs_msg_dds__JointState_>(
      impl_->joints, &sensor_msgs_msg_dds__JointState__desc, kTopicJointStates,
      [&](sensor_msgs_msg_dds__JointState_* m) { EncodeJointStates(j, m); });
}

Status DaemonEndpoint::PublishResult(const ScanResult& r) {
  return WriteSample<armeye_msgs_msg_dds__ScanResult_>(
      impl_->result, &armeye_msgs_msg_dds__ScanResult__desc, kTopicScanResult,
      [&](armeye_msgs_msg_dds__ScanResult_* m) { EncodeResult(r, m); });
}

Status DaemonEndpoint::PublishHandles(const DetectionSet& d) {
  return WriteSample<vision_msgs_msg_dds__Detection3DArray_>(
      impl_->handles, &vision_msgs_msg_dds__Detection3DArray__desc, kTopicHandles,
      [&](vision_msgs_msg_dds__Detection3DArray_* m) { EncodeDetections(d, m); });
}

Status DaemonEndpoint::PublishObjectBoxes(const DetectionSet& d) {
  return WriteSample<vision_msgs_msg_dds__Detection3DArray_>(
      impl_->boxes, &vision_msgs_msg_dds__Detection3DArray__desc, kTopicObjectBoxes,
      [&](vision_msgs_msg_dds__Detection3DArray_* m) { EncodeDetections(d, m); });
}

Status DaemonEndpoint::PublishObjects(const LabelledCloud& c) {
  return WriteSample<sensor_msgs_msg_dds__PointCloud2_>(
      impl_->objects, &sensor_msgs_msg_dds__PointCloud2__desc, kTopicObjects,
      [&](sensor_msgs_msg_dds__PointCloud2_* m) { EncodeCloud(c, m); });
}

Status DaemonEndpoint::PublishMarkers(const DetectionSet& handles, const DetectionSet& objects) {
  return WriteSample<visualization_msgs_msg_dds__MarkerArray_>(
      impl_->markers, &visualization_msgs_msg_dds__MarkerArray__desc, kTopicMarkers,
      [&](visualization_msgs_msg_dds__MarkerArray_* m) { EncodeMarkers(handles, objects, m); });
}

std::vector<ScanRequest> DaemonEndpoint::TakeRequests() {
  std::vector<ScanRequest> out;
  TakeAll<armeye_msgs_msg_dds__ScanRequest_>(
      impl_->requests,
      [&](const armeye_msgs_msg_dds__ScanRequest_& m) { out.push_back(DecodeRequest(m)); });
  return out;
}

bool DaemonEndpoint::WaitForRequest(double timeout_s) {
  return impl_->waiter.Wait(timeout_s);
}

// ---------------------------------------------------------------- client side

struct ClientEndpoint::Impl {
  explicit Impl(dds_entity_t pp)
      : request(MakeWriter(pp, kTopicScanRequest, &armeye_msgs_msg_dds__ScanRequest__desc, 16)),
        result(MakeReader(pp, kTopicScanResult, &armeye_msgs_msg_dds__ScanResult__desc,
                          ReaderKind::kLatched, 16)),
        handles(MakeReader(pp, kTopicHandles, &vision_msgs_msg_dds__Detection3DArray__desc,
                           ReaderKind::kLatched, 4)),
        boxes(MakeReader(pp, kTopicObjectBoxes, &vision_msgs_msg_dds__Detection3DArray__desc,
                         ReaderKind::kLatched, 4)),
        objects(MakeReader(pp, kTopicObjects, &sensor_msgs_msg_dds__PointCloud2__desc,
                           ReaderKind::kLatched, 4)),
        status(MakeReader(pp, kTopicStatus, &armeye_msgs_msg_dds__Status__desc,
                          ReaderKind::kLatched, 4)),
        waiter(pp) {
    for (const Entity* r : {&result, &handles, &boxes, &objects, &status}) waiter.Attach(*r);
  }
  Entity request, result, handles, boxes, objects, status;
  Waiter waiter;
};

ClientEndpoint::ClientEndpoint(DdsNode& node) : impl_(std::make_unique<Impl>(node.handle())) {}
ClientEndpoint::~ClientEndpoint() = default;

bool ClientEndpoint::WaitForDaemon(double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  for (;;) {
    dds_publication_matched_status_t pub{};
    dds_get_publication_matched_status(impl_->request.get(), &pub);
    bool ok = pub.current_count > 0;
    for (const Entity* r : {&impl_->result, &impl_->handles, &impl_->objects, &impl_->boxes}) {
      dds_subscription_matched_status_t sub{};
      dds_get_subscription_matched_status(r->get(), &sub);
      ok = ok && sub.current_count > 0;
    }
    if (ok) {
      // Discovery is asymmetric: our side has matched the daemon's endpoints, but the daemon
      // may not yet know our request writer, and a sample from an unknown writer is dropped.
      // Give the remote side the same moment before the first write.
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      return true;
    }
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

Status ClientEndpoint::Send(const ScanRequest& r) {
  return WriteSample<armeye_msgs_msg_dds__ScanRequest_>(
      impl_->request, &armeye_msgs_msg_dds__ScanRequest__desc, kTopicScanRequest,
      [&](armeye_msgs_msg_dds__ScanRequest_* m) { EncodeRequest(r, m); });
}

std::vector<ClientSample> ClientEndpoint::Poll(double timeout_s) {
  impl_->waiter.Wait(timeout_s);
  std::vector<ClientSample> out;
  TakeAll<armeye_msgs_msg_dds__ScanResult_>(
      impl_->result, [&](const armeye_msgs_msg_dds__ScanResult_& m) {
        ClientSample s{ClientSample::Kind::kResult, DecodeResult(m), {}, {}, {}};
        out.push_back(std::move(s));
      });
  TakeAll<vision_msgs_msg_dds__Detection3DArray_>(
      impl_->handles, [&](const vision_msgs_msg_dds__Detection3DArray_& m) {
        ClientSample s{ClientSample::Kind::kHandles, {}, DecodeDetections(m), {}, {}};
        out.push_back(std::move(s));
      });
  TakeAll<vision_msgs_msg_dds__Detection3DArray_>(
      impl_->boxes, [&](const vision_msgs_msg_dds__Detection3DArray_& m) {
        ClientSample s{ClientSample::Kind::kObjectBoxes, {}, DecodeDetections(m), {}, {}};
        out.push_back(std::move(s));
      });
  TakeAll<sensor_msgs_msg_dds__PointCloud2_>(
      impl_->objects, [&](const sensor_msgs_msg_dds__PointCloud2_& m) {
        ClientSample s{ClientSample::Kind::kObjects, {}, {}, {}, {}};
        std::string error;
        if (DecodeCloud(m, &s.cloud, &error)) out.push_back(std::move(s));
      });
  TakeAll<armeye_msgs_msg_dds__Status_>(impl_->status, [&](const armeye_msgs_msg_dds__Status_& m) {
    ClientSample s{ClientSample::Kind::kStatus, {}, {}, {}, DecodeStatus(m)};
    out.push_back(std::move(s));
  });
  return out;
}

// ---------------------------------------------------------------- generic listener

namespace {

struct ListenerSub {
  std::string name;
  Entity reader;
  std::function<void(const Entity&, std::vector<std::pair<std::string, nlohmann::json>>*)> take;
};

}  // namespace

struct TopicListener::Impl {
  explicit Impl(dds_entity_t pp) : waiter(pp) {}
  std::vector<ListenerSub> subs;
  Waiter waiter;
};

namespace {

template <typename T>
using ToJsonFn = std::function<nlohmann::json(const T&)>;

template <typename T>
ListenerSub MakeSub(dds_entity_t pp, const std::string& name, const dds_topic_descriptor_t* desc,
                    ReaderKind kind, ToJsonFn<T> to_json) {
  ListenerSub sub;
  sub.name = name;
  sub.reader = MakeReader(pp, name.c_str(), desc, kind, 16);
  sub.take = [name, to_json](const Entity& reader,
                             std::vector<std::pair<std::string, nlohmann::json>>* out) {
    TakeAll<T>(reader, [&](const T& m) {
      nlohmann::json j = to_json(m);
      out->emplace_back(name, std::move(j));
    });
  };
  return sub;
}

nlohmann::json Stamped(nlohmann::json j, std::int64_t stamp_ns) {
  j["stamp_ns"] = stamp_ns;
  return j;
}

}  // namespace

TopicListener::TopicListener(DdsNode& node, const std::vector<TopicInfo>& topics, bool latched)
    : impl_(std::make_unique<Impl>(node.handle())) {
  const dds_entity_t pp = node.handle();
  for (const TopicInfo& t : topics) {
    // Latched readers need transient-local writers: only the daemon's own topics have them.
    const ReaderKind kind =
        latched && t.daemon_publishes ? ReaderKind::kLatched : ReaderKind::kCompatible;
    const std::string& n = t.dds_name;
    if (n == kTopicHandles || n == kTopicObjectBoxes) {
      impl_->subs.push_back(MakeSub<vision_msgs_msg_dds__Detection3DArray_>(
          pp, n, &vision_msgs_msg_dds__Detection3DArray__desc, kind,
          [](const vision_msgs_msg_dds__Detection3DArray_& m) {
            const DetectionSet d = DecodeDetections(m);
            return Stamped(ToJson(d), d.stamp_ns);
          }));
    } else if (n == kTopicObjects) {
      impl_->subs.push_back(MakeSub<sensor_msgs_msg_dds__PointCloud2_>(
          pp, n, &sensor_msgs_msg_dds__PointCloud2__desc, kind,
          [](const sensor_msgs_msg_dds__PointCloud2_& m) {
            LabelledCloud c;
            std::string error;
            if (!DecodeCloud(m, &c, &error)) return nlohmann::json{{"error", error}};
            return Stamped(ToJson(c), c.stamp_ns);
          }));
    } else if (n == kTopicMarkers) {
      impl_->subs.push_back(MakeSub<visualization_msgs_msg_dds__MarkerArray_>(
          pp, n, &visualization_msgs_msg_dds__MarkerArray__desc, kind,
          [](const visualization_msgs_msg_dds__MarkerArray_& m) { return MarkersToJson(m); }));
    } else if (n == kTopicJointStates) {
      impl_->subs.push_back(MakeSub<sensor_msgs_msg_dds__JointState_>(
          pp, n, &sensor_msgs_msg_dds__JointState__desc, kind,
          [](const sensor_msgs_msg_dds__JointState_& m) {
            const JointStates j = DecodeJointStates(m);
            return Stamped(ToJson(j), j.stamp_ns);
          }));
    } else if (n == kTopicStatus) {
      impl_->subs.push_back(
          MakeSub<armeye_msgs_msg_dds__Status_>(pp, n, &armeye_msgs_msg_dds__Status__desc, kind,
                                                [](const armeye_msgs_msg_dds__Status_& m) {
                                                  const StatusReport s = DecodeStatus(m);
                                                  return Stamped(ToJson(s), s.stamp_ns);
                                                }));
    } else if (n == kTopicScanRequest) {
      impl_->subs.push_back(MakeSub<armeye_msgs_msg_dds__ScanRequest_>(
          pp, n, &armeye_msgs_msg_dds__ScanRequest__desc, kind,
          [](const armeye_msgs_msg_dds__ScanRequest_& m) {
            const ScanRequest r = DecodeRequest(m);
            return Stamped(ToJson(r), r.stamp_ns);
          }));
    } else if (n == kTopicScanResult) {
      impl_->subs.push_back(MakeSub<armeye_msgs_msg_dds__ScanResult_>(
          pp, n, &armeye_msgs_msg_dds__ScanResult__desc, kind,
          [](const armeye_msgs_msg_dds__ScanResult_& m) {
            const ScanResult r = DecodeResult(m);
            return Stamped(ToJson(r), r.stamp_ns);
          }));
    } else {
      throw std::runtime_error("topic " + n + ": not part of armeye's interface");
    }
    impl_->waiter.Attach(impl_->subs.back().reader);
  }
}

TopicListener::~TopicListener() = default;

std::vector<std::pair<std::string, nlohmann::json>> TopicListener::Poll(double timeout_s) {
  impl_->waiter.Wait(timeout_s);
  std::vector<std::pair<std::string, nlohmann::json>> out;
  for (ListenerSub& s : impl_->subs) s.take(s.reader, &out);
  return out;
}

}  // namespace armeye::daemon
