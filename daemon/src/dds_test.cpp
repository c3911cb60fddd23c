#include "armeye/daemon/dds.hpp"

#include <chrono>
#include <vector>

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>
#include <gtest/gtest.h>

#include "armeye_msgs.h"
#include "dds_test_env.hpp"

namespace armeye::daemon {
namespace {

using Clock = std::chrono::steady_clock;

template <typename Pred>
std::vector<ClientSample> PollUntil(ClientEndpoint& client, double timeout_s, Pred done) {
  std::vector<ClientSample> all;
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < deadline && !done(all)) {
    for (ClientSample& s : client.Poll(0.05)) all.push_back(std::move(s));
  }
  return all;
}

TEST(Dds, DomainComesFromRosDomainId) {
  setenv("ROS_DOMAIN_ID", "17", 1);
  EXPECT_EQ(DomainIdFromEnvironment(), 17);
  setenv("ROS_DOMAIN_ID", "300", 1);
  EXPECT_THROW(DomainIdFromEnvironment(), std::runtime_error);
  setenv("ROS_DOMAIN_ID", "x1", 1);
  EXPECT_THROW(DomainIdFromEnvironment(), std::runtime_error);
  unsetenv("ROS_DOMAIN_ID");
  EXPECT_EQ(DomainIdFromEnvironment(), 0);
}

TEST(Dds, ClientRequestReachesDaemonAndResultComesBackOverLoopback) {
  const int domain = testing::UseLoopbackDds();
  DdsNode daemon_node(domain);
  DdsNode client_node(domain);
  DaemonEndpoint daemon(daemon_node);
  ClientEndpoint client(client_node);
  ASSERT_TRUE(client.WaitForDaemon(10.0)) << "no discovery on loopback, domain " << domain;

  ASSERT_TRUE(client.Send({"req-1", 2, 100, 50, RealtimeNowNs()}).ok());
  std::vector<ScanRequest> got;
  const auto deadline = Clock::now() + std::chrono::seconds(5);
  while (got.empty() && Clock::now() < deadline) {
    daemon.WaitForRequest(0.1);
    got = daemon.TakeRequests();
  }
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].request_id, "req-1");
  EXPECT_EQ(got[0].mode, 2);
  EXPECT_EQ(got[0].seed_u, 100);
  EXPECT_EQ(got[0].seed_v, 50);

  DetectionSet handles;
  handles.stamp_ns = RealtimeNowNs();
  OrientedBox box;
  box.center_m = {0.6, 0.0, 0.95};
  box.size_m = {0.12, 0.02, 0.06};
  handles.detections.push_back({"req-1/0", "door_handle", 0.9, box, 0});
  ASSERT_TRUE(daemon.PublishHandles(handles).ok());
  ScanResult result;
  result.request_id = "req-1";
  result.handles = 1;
  result.stamp_ns = handles.stamp_ns;
  ASSERT_TRUE(daemon.PublishResult(result).ok());

  const auto all = PollUntil(client, 5.0, [](const std::vector<ClientSample>& s) {
    int n = 0;
    for (const auto& x : s) {
      n += x.kind == ClientSample::Kind::kResult || x.kind == ClientSample::Kind::kHandles;
    }
    return n >= 2;
  });
  bool saw_result = false, saw_handles = false;
  for (const ClientSample& s : all) {
    if (s.kind == ClientSample::Kind::kResult) {
      saw_result = true;
      EXPECT_EQ(s.result.request_id, "req-1");
      EXPECT_EQ(s.result.stamp_ns, handles.stamp_ns);
    }
    if (s.kind == ClientSample::Kind::kHandles) {
      saw_handles = true;
      ASSERT_EQ(s.detections.detections.size(), 1u);
      EXPECT_TRUE(s.detections.detections[0].box.center_m.isApprox(box.center_m));
    }
  }
  EXPECT_TRUE(saw_result);
  EXPECT_TRUE(saw_handles);
}

TEST(Dds, LateListenerGetsLatestStatusFromTransientLocalWriter) {
  const int domain = testing::UseLoopbackDds();
  DdsNode daemon_node(domain);
  DaemonEndpoint daemon(daemon_node);
  StatusReport s;
  s.state = LifecycleState::kError;
  s.fault = "joint j2: heartbeat lost";
  s.stamp_ns = RealtimeNowNs();
  ASSERT_TRUE(daemon.PublishStatus(s).ok());

  DdsNode listener_node(domain);
  TopicListener listener(listener_node, {*FindTopic("status")});
  std::vector<std::pair<std::string, nlohmann::json>> got;
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while (got.empty() && Clock::now() < deadline) got = listener.Poll(0.1);
  ASSERT_FALSE(got.empty());
  EXPECT_EQ(got[0].first, "rt/armeye/status");
  EXPECT_EQ(got[0].second["state"], "error");
  EXPECT_EQ(got[0].second["fault"], "joint j2: heartbeat lost");
}

TEST(Dds, RequestIsPlainXcdr1LittleEndianOnTheWire) {
  const int domain = testing::UseLoopbackDds();
  DdsNode node(domain);
  const dds_entity_t pp = node.handle();
  const dds_entity_t topic = dds_create_topic(pp, &armeye_msgs_msg_dds__ScanRequest__desc,
                                              kTopicScanRequest, nullptr, nullptr);
  ASSERT_GT(topic, 0);
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  const dds_entity_t reader = dds_create_reader(pp, topic, qos, nullptr);
  dds_delete_qos(qos);
  ASSERT_GT(reader, 0);

  ClientEndpoint client(node);
  ASSERT_TRUE(client.Send({"r1", 2, 10, 20, 1'000'000'002LL}).ok());
  struct ddsi_serdata* sd = nullptr;
  dds_sample_info_t info;
  dds_return_t n = 0;
  for (int i = 0; i < 100 && n <= 0; ++i) {
    n = dds_takecdr(reader, &sd, 1, &info, 0);
    if (n <= 0) dds_sleepfor(DDS_MSECS(20));
  }
  ASSERT_EQ(n, 1);
  const std::uint32_t size = ddsi_serdata_size(sd);
  std::vector<std::uint8_t> bytes(size);
  ddsi_serdata_to_ser(sd, 0, size, bytes.data());
  ddsi_serdata_unref(sd);
  // Encapsulation CDR_LE (XCDR1), then Header {stamp {1 s, 2 ns}, frame_id ""}, request_id "r1",
  // mode 2, seed (10, 20) with XCDR1 alignment.
  const std::vector<std::uint8_t> expected = {
      0x00, 0x01, 0x00, 0x00,                          // encapsulation
      0x01, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00,  // stamp
      0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,  // "" + padding
      0x03, 0x00, 0x00, 0x00, 'r',  '1',  0x00,        // "r1"
      0x02,                                            // mode
      0x0a, 0x00, 0x00, 0x00, 0x14, 0x00, 0x00, 0x00,  // seed_u, seed_v
  };
  EXPECT_EQ(bytes, expected);
}

}  // namespace
}  // namespace armeye::daemon
