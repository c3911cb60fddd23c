#include "armeye/daemon/daemon.hpp"

#include <unistd.h>

#include <fstream>
#include <map>
#include <optional>
#include <thread>

#include <gtest/gtest.h>

#include "armeye/drivers/arm_ideal_bus.hpp"
#include "daemon_test_scan.hpp"
#include "dds_test_env.hpp"

namespace armeye::daemon {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

fs::path TempDir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("armeye_daemon_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

DaemonConfig TestConfig(const fs::path& root) {
  const fs::path scan_dir = root / "recorded";
  WriteScan(testing::MakeDoorScan(), scan_dir);
  DaemonConfig c;
  c.state_dir = root / "state";
  c.control_rate_hz = 100;
  c.status_rate_hz = 5;
  c.joint_states_rate_hz = 50;
  c.arm.driver = "ideal";
  c.arm.joints = {"j1", "j2", "j3", "j4", "j5"};
  c.acquisition.replay_scan = scan_dir;
  c.processing.depth = c.processing.handle = c.processing.objects = "ground_truth";
  c.processing.object_at_pixel = "objects";  // the truth's object under the seed
  return c;
}

/// A daemon running its control loop in a thread, and a client on the same loopback domain.
class RunningDaemon {
 public:
  explicit RunningDaemon(DaemonConfig config, DaemonParts parts)
      : domain_(testing::UseLoopbackDds()), daemon_node_(domain_), client_node_(domain_) {
    IdealJointBus* arm = dynamic_cast<IdealJointBus*>(parts.arm.get());
    arm_ = arm;
    daemon_ = std::make_unique<Daemon>(std::move(config), std::move(parts), daemon_node_, nullptr);
    client_ = std::make_unique<ClientEndpoint>(client_node_);
    EXPECT_TRUE(daemon_->Start().ok());
    thread_ = std::thread([this] { daemon_->Run(stop_); });
    EXPECT_TRUE(client_->WaitForDaemon(10.0));
  }
  ~RunningDaemon() {
    stop_ = true;
    thread_.join();
  }

  /// Sends a request and waits for its final result (not ACCEPTED); collects everything else.
  ScanResult Request(ScanRequest r, double timeout_s = 20.0) {
    r.stamp_ns = RealtimeNowNs();
    EXPECT_TRUE(client_->Send(r).ok());
    const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < deadline) {
      std::optional<ScanResult> result;
      for (ClientSample& s : client_->Poll(0.05)) {
        if (s.kind == ClientSample::Kind::kResult && s.result.request_id == r.request_id &&
            s.result.status != ResultStatus::kAccepted) {
          result = s.result;
        }
        samples.push_back(std::move(s));
      }
      if (result) {
        // Detections are published just before the result; give late ones a moment.
        for (ClientSample& later : client_->Poll(0.2)) samples.push_back(std::move(later));
        return *result;
      }
    }
    ADD_FAILURE() << "no result for " << r.request_id;
    return {};
  }

  /// Waits until a status sample satisfies `pred`.
  bool WaitForStatus(const std::function<bool(const StatusReport&)>& pred, double timeout_s) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < deadline) {
      bool met = false;
      for (ClientSample& s : client_->Poll(0.05)) {
        met = met || (s.kind == ClientSample::Kind::kStatus && pred(s.status));
        samples.push_back(std::move(s));
      }
      if (met) return true;
    }
    return false;
  }

  Daemon& daemon() { return *daemon_; }
  IdealJointBus* arm() { return arm_; }
  Status Send(const ScanRequest& r) { return client_->Send(r); }
  std::vector<ClientSample> samples;

 private:
  int domain_;
  DdsNode daemon_node_, client_node_;
  std::unique_ptr<Daemon> daemon_;
  std::unique_ptr<ClientEndpoint> client_;
  IdealJointBus* arm_ = nullptr;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST(DaemonConfig, TheShippedSimulatedRobotConfigurationIsValid) {
  std::vector<std::string> problems;
  const DaemonConfig c =
      LoadDaemonConfig(fs::path(ARMEYE_SOURCE_DIR) / "configs/sim.yaml", &problems);
  for (const std::string& p :
       c.Problems(AvailableDepthMethods(), AvailableHandleMethods(), AvailableObjectMethods())) {
    problems.push_back(p);
  }
  EXPECT_TRUE(problems.empty()) << problems.front();
  EXPECT_EQ(c.acquisition.source, "robot");
  EXPECT_EQ(c.processing.objects, "ch3");
  EXPECT_EQ(c.acquisition.objects_view.scene.filename(), "clutter-1.yaml");
}

TEST(DaemonConfig, RobotSourceNeedsTheRobotArmARobotAndValidViews) {
  const fs::path root = TempDir("robotconfig");
  const fs::path file = root / "bad.yaml";
  std::ofstream(file) << "daemon:\n  state_dir: s\n  arm: {driver: ideal, joints: [a]}\n"
                         "  acquisition:\n    source: robot\n    views:\n"
                         "      objects: {target: {position_m: [1, 2]}, colour: red}\n"
                         "      pixel: {}\n"
                         "  processing: {objects_depth: magic, object_at_pixel: magic, "
                         "segment_params: nowhere.yaml, oneclick_params: nowhere.yaml}\n";
  std::vector<std::string> problems;
  const DaemonConfig c = LoadDaemonConfig(file, &problems);
  for (const std::string& p : c.Problems(AvailableDepthMethods(), AvailableHandleMethods(),
                                         AvailableObjectMethods(), AvailablePixelMethods())) {
    problems.push_back(p);
  }
  auto has = [&](const std::string& prefix) {
    for (const std::string& p : problems) {
      if (p.rfind(prefix, 0) == 0) return true;
    }
    return false;
  };
  std::string all;
  for (const std::string& p : problems) all += p + "\n";
  EXPECT_TRUE(has("daemon.acquisition.views.objects.target.position_m: expected a list of 3"))
      << all;
  EXPECT_TRUE(has("daemon.acquisition.views.objects.colour: unknown key")) << all;
  EXPECT_TRUE(has("daemon.acquisition.views.pixel: unknown key")) << all;
  EXPECT_TRUE(has("daemon.arm.driver: must be robot exactly when")) << all;
  EXPECT_TRUE(has("daemon.acquisition.source robot: ")) << all;  // no robot sections
  EXPECT_TRUE(has("daemon.processing.objects_depth: 'magic' is not available")) << all;
  EXPECT_TRUE(has("daemon.processing.object_at_pixel: 'magic' is not available")) << all;
  EXPECT_TRUE(has("daemon.processing.segment_params: ")) << all;
  EXPECT_TRUE(has("daemon.processing.oneclick_params: ")) << all;
}

/// configs/sim.yaml with in-process ideal joints (no drives process), paths made absolute.
fs::path IdealRobotConfig(const fs::path& root) {
  const fs::path configs = fs::path(ARMEYE_SOURCE_DIR) / "configs";
  std::ifstream in(configs / "sim.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), {});
  auto replace = [&](const std::string& from, const std::string& to) {
    for (auto at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size()))
      text.replace(at, from.size(), to);
  };
  replace("scene: scenes/", "scene: " + (configs / "scenes").string() + "/");
  replace("segment_params: segment_params.yaml",
          "segment_params: " + (configs / "segment_params.yaml").string());
  replace("ideal_joints: false", "ideal_joints: true");
  const fs::path file = root / "robot.yaml";
  std::ofstream(file) << text;
  return file;
}

TEST(RobotParts, EnableStartsTheRobotReadGivesItsJointsAndDisableStopsItBesideTheCaller) {
  const fs::path root = TempDir("robotparts");
  std::vector<std::string> problems;
  const DaemonConfig c = LoadDaemonConfig(IdealRobotConfig(root), &problems);
  ASSERT_TRUE(problems.empty()) << problems.front();
  RobotParts parts = MakeRobotParts(c, "");
  ASSERT_TRUE(parts.arm && parts.acquisition);
  EXPECT_EQ(parts.acquisition->ImageSize(), (std::pair<int, int>{656, 491}));
  ASSERT_EQ(parts.arm->size(), 5u);
  EXPECT_EQ(parts.arm->names()[0], "waist");
  std::vector<JointState> joints;
  ASSERT_TRUE(parts.arm->Open().ok());
  ASSERT_TRUE(parts.arm->Read(&joints).ok());
  EXPECT_TRUE(joints.empty()) << "no readings before the robot runs";
  EXPECT_FALSE(parts.arm->Write(std::vector<double>(5, 0.0)).ok());

  for (int round = 0; round < 2; ++round) {  // the second round is RECOVER's restart
    const Status enabled = parts.arm->Enable();
    ASSERT_TRUE(enabled.ok()) << enabled.message();
    const auto deadline = Clock::now() + std::chrono::seconds(5);
    do {
      ASSERT_TRUE(parts.arm->Read(&joints).ok());
    } while (joints.empty() && Clock::now() < deadline);
    ASSERT_EQ(joints.size(), 5u);
    EXPECT_TRUE(joints[0].enabled);
    EXPECT_GT(joints[0].stamp_ns, 0);
    EXPECT_TRUE(parts.arm->Disable().ok());
    ASSERT_TRUE(parts.arm->Read(&joints).ok());  // stopping or stopped: nothing to read
    EXPECT_TRUE(joints.empty());
  }
  ScanRequest r;
  r.request_id = "stopped";
  std::atomic<bool> cancel{false};
  const Status scan = parts.acquisition->Acquire(r, root / "scan", cancel);
  EXPECT_FALSE(scan.ok());
  EXPECT_NE(scan.message().find("not running"), std::string::npos) << scan.message();
  parts.arm->Close();
}

TEST(DaemonConfig, EveryProblemIsOneLineNamingItsKey) {
  const fs::path root = TempDir("config");
  const fs::path file = root / "bad.yaml";
  std::ofstream(file) << "daemon:\n  queue_capacity: 100\n  control_rate_hz: fast\n"
                         "  colour: blue\n  arm: {driver: can9}\n"
                         "  acquisition: {source: replay, replay_scan: nowhere}\n"
                         "  processing: {depth: magic}\n"
                         "dds: {domain_id: 300, frame_id: ''}\n";
  std::vector<std::string> problems;
  const DaemonConfig c = LoadDaemonConfig(file, &problems);
  for (const std::string& p :
       c.Problems(AvailableDepthMethods(), AvailableHandleMethods(), AvailableObjectMethods())) {
    problems.push_back(p);
  }
  auto has = [&](const std::string& prefix) {
    for (const std::string& p : problems) {
      if (p.rfind(prefix, 0) == 0) return true;
    }
    return false;
  };
  EXPECT_TRUE(has("daemon.control_rate_hz: expected a number"));
  EXPECT_TRUE(has("daemon.colour: unknown key"));
  EXPECT_TRUE(has("daemon.queue_capacity: must be in [0, 64], got 100"));
  EXPECT_TRUE(has("daemon.arm.driver: 'can9'"));
  EXPECT_TRUE(has("daemon.acquisition.replay_scan: "));
  EXPECT_TRUE(has("daemon.processing.depth: 'magic' is not available"));
  EXPECT_TRUE(has("dds.domain_id: must be in [0, 232], got 300"));
  EXPECT_TRUE(has("dds.frame_id: must not be empty"));
  EXPECT_TRUE(has("daemon.state_dir: not set"));
  for (const std::string& p : problems) EXPECT_EQ(p.find('\n'), std::string::npos) << p;
}

TEST(DaemonConfig, ShippedDaemonYamlHasOnlyKnownWellTypedKeys) {
  std::vector<std::string> problems;
  const DaemonConfig c =
      LoadDaemonConfig(fs::path(ARMEYE_SOURCE_DIR) / "configs" / "daemon.yaml", &problems);
  EXPECT_TRUE(problems.empty()) << problems.front();
  EXPECT_EQ(c.arm.driver, "ideal");
  EXPECT_EQ(c.arm.joints.size(), 5u);
  EXPECT_EQ(c.queue_capacity, 4);
  EXPECT_EQ(c.processing.oneclick_params.filename(), "oneclick_params.yaml");
  const std::vector<std::string> late =
      c.Problems(AvailableDepthMethods(), AvailableHandleMethods(), AvailableObjectMethods(),
                 AvailablePixelMethods());
  EXPECT_TRUE(late.empty()) << late.front();
}

TEST(ScanStore, PrunesOldestScansBeyondTheBudgetButNeverTheNewest) {
  const fs::path root = TempDir("store");
  ScanStore store(root, 3, 1000.0);
  std::vector<fs::path> dirs;
  for (int i = 0; i < 5; ++i) {
    fs::path d;
    ASSERT_TRUE(store.NewScanDir("req/" + std::to_string(i), &d).ok());
    std::ofstream(d / "scan.yaml") << "x";
    dirs.push_back(d);
  }
  EXPECT_EQ(dirs[0].filename().string().find('/'), std::string::npos);
  EXPECT_EQ(store.Prune(dirs.back()), 2);
  const auto left = store.Scans();
  ASSERT_EQ(left.size(), 3u);
  EXPECT_EQ(left.front(), dirs[2]);
  EXPECT_EQ(left.back(), dirs[4]);

  ScanStore tiny(root, 100, 1e-6);  // one byte: only the kept scan survives
  EXPECT_EQ(tiny.Prune(dirs[4]), 2);
  ASSERT_EQ(tiny.Scans().size(), 1u);
  EXPECT_EQ(tiny.Scans().front(), dirs[4]);
}

TEST(ScanRequest, ValidationNamesWhatIsWrong) {
  std::string e;
  EXPECT_FALSE(ValidateRequest({"", 0, 0, 0, 0}, 0, 0, &e));
  EXPECT_EQ(e, "request_id is empty");
  EXPECT_FALSE(ValidateRequest({"a b", 0, 0, 0, 0}, 0, 0, &e));
  EXPECT_FALSE(ValidateRequest({"r", 9, 0, 0, 0}, 0, 0, &e));
  EXPECT_NE(e.find("mode 9 is not"), std::string::npos);
  EXPECT_FALSE(ValidateRequest({"r", 2, 64, 10, 0}, 64, 48, &e));
  EXPECT_EQ(e, "seed pixel (64, 10) is outside the image (64x48)");
  EXPECT_TRUE(ValidateRequest({"r", 2, 63, 47, 0}, 64, 48, &e));
  EXPECT_TRUE(ValidateRequest({"r", 0, -5, 0, 0}, 64, 48, &e));  // seed ignored for doors
}

TEST(PrincipalBox, EnclosesARotatedCuboidTightly) {
  std::vector<Eigen::Vector3f> pts;
  const Eigen::Matrix3f R = Eigen::AngleAxisf(0.5f, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  for (int i = 0; i <= 20; ++i) {
    for (int j = 0; j <= 4; ++j) {
      for (int k = 0; k <= 2; ++k) {
        pts.push_back(R * Eigen::Vector3f(0.01f * i, 0.01f * j, 0.01f * k) +
                      Eigen::Vector3f(1, 2, 3));
      }
    }
  }
  const OrientedBox b = PrincipalBox(pts);
  EXPECT_NEAR(b.size_m.x(), 0.20, 1e-5);
  EXPECT_NEAR(b.size_m.y(), 0.04, 1e-5);
  EXPECT_NEAR(b.size_m.z(), 0.02, 1e-5);
  EXPECT_NEAR(std::abs(b.axes.row(0).dot(R.col(0).cast<double>().transpose())), 1.0, 1e-6);
  EXPECT_NEAR(b.axes.determinant(), 1.0, 1e-9);
  for (const auto& p : pts) EXPECT_TRUE(b.Contains(p.cast<double>(), 1e-6));
}

TEST(Daemon, AnswersDoorObjectsPixelAndMalformedRequestsAndSavesEveryScan) {
  const fs::path root = TempDir("requests");
  DaemonConfig config = TestConfig(root);
  RunningDaemon d(config, MakeParts(config));
  EXPECT_EQ(d.daemon().state(), LifecycleState::kActive);

  const ScanResult door = d.Request({"door-1", 0, 0, 0, 0});
  EXPECT_EQ(door.status, ResultStatus::kOk) << door.message;
  EXPECT_EQ(door.handles, 1u);
  EXPECT_TRUE(fs::exists(fs::path(door.scan_path) / "scan.yaml"));
  EXPECT_TRUE(fs::exists(fs::path(door.scan_path) / "results" / "handle.json"));
  EXPECT_TRUE(fs::exists(fs::path(door.scan_path) / "result.json"));
  const HandleTruth truth = *testing::MakeDoorScan().gt.handle;
  bool saw_handle = false;
  for (const ClientSample& s : d.samples) {
    if (s.kind != ClientSample::Kind::kHandles || s.detections.stamp_ns != door.stamp_ns) continue;
    ASSERT_EQ(s.detections.detections.size(), 1u);
    EXPECT_EQ(s.detections.frame_id, "base_link");
    EXPECT_LT((s.detections.detections[0].box.center_m - truth.box.center_m).norm(), 1e-9);
    saw_handle = true;
  }
  EXPECT_TRUE(saw_handle);

  const ScanResult objects = d.Request({"objects-1", 1, 0, 0, 0});
  EXPECT_EQ(objects.status, ResultStatus::kOk) << objects.message;
  EXPECT_EQ(objects.objects, 2u);
  std::map<std::uint32_t, int> labels;
  for (const ClientSample& s : d.samples) {
    if (s.kind != ClientSample::Kind::kObjects || s.cloud.stamp_ns != objects.stamp_ns) continue;
    for (std::uint32_t l : s.cloud.cloud.label) ++labels[l];
  }
  EXPECT_EQ(labels[1], 20 * 8);
  EXPECT_EQ(labels[2], 10 * 10);

  const ScanResult pixel = d.Request({"pixel-1", 2, 8, 36, 0});
  EXPECT_EQ(pixel.status, ResultStatus::kOk) << pixel.message;
  EXPECT_EQ(pixel.objects, 1u);

  const ScanResult background = d.Request({"pixel-2", 2, 60, 2, 0});
  EXPECT_EQ(background.status, ResultStatus::kFailed);
  EXPECT_NE(background.message.find("background"), std::string::npos) << background.message;
  EXPECT_TRUE(fs::exists(fs::path(background.scan_path) / "scan.yaml"));  // saved anyway

  const ScanResult bad_mode = d.Request({"bad-1", 7, 0, 0, 0});
  EXPECT_EQ(bad_mode.status, ResultStatus::kRejected);
  EXPECT_NE(bad_mode.message.find("mode 7"), std::string::npos);
  const ScanResult outside = d.Request({"bad-2", 2, 640, 10, 0});
  EXPECT_EQ(outside.status, ResultStatus::kRejected);
  EXPECT_NE(outside.message.find("outside the image (64x48)"), std::string::npos);

  // Still serving after the bad ones.
  EXPECT_EQ(d.Request({"door-2", 0, 0, 0, 0}).status, ResultStatus::kOk);
  const StatusReport s = d.daemon().status();
  EXPECT_EQ(s.requests_received, 7u);
  EXPECT_EQ(s.requests_succeeded, 4u);
  EXPECT_EQ(s.requests_failed, 1u);
  EXPECT_EQ(s.requests_rejected, 2u);
  EXPECT_EQ(s.scans_saved, 5u);
}

TEST(Daemon, JointFaultStopsMotionPublishesTheFaultAndRecoversOnRequest) {
  const fs::path root = TempDir("fault");
  DaemonConfig config = TestConfig(root);
  RunningDaemon d(config, MakeParts(config));
  ASSERT_NE(d.arm(), nullptr);
  d.WaitForStatus([](const StatusReport& s) { return s.state == LifecycleState::kActive; }, 5.0);
  d.arm()->InjectFault(2, "EMCY 0x2310 over-current");
  EXPECT_TRUE(d.WaitForStatus(
      [](const StatusReport& s) {
        return s.state == LifecycleState::kError &&
               s.fault == "joint j3: EMCY 0x2310 over-current" && s.faults == 1;
      },
      5.0));
  std::vector<JointState> js;
  d.arm()->Read(&js);
  for (const JointState& j : js) EXPECT_FALSE(j.enabled);

  const ScanResult refused = d.Request({"door-x", 0, 0, 0, 0});
  EXPECT_EQ(refused.status, ResultStatus::kBusy);
  EXPECT_NE(refused.message.find("send RECOVER"), std::string::npos) << refused.message;

  // RECOVER resets the drive faults and re-enables.
  const ScanResult recovered = d.Request({"recover-1", 3, 0, 0, 0});
  EXPECT_EQ(recovered.status, ResultStatus::kOk) << recovered.message;
  EXPECT_EQ(d.daemon().state(), LifecycleState::kActive);
  EXPECT_EQ(d.Request({"door-y", 0, 0, 0, 0}).status, ResultStatus::kOk);
}

/// An ideal arm whose re-enable takes a while, like a robot restarting its drives.
class SlowRecoveryBus : public JointBus {
 public:
  explicit SlowRecoveryBus(std::unique_ptr<JointBus> inner) : inner_(std::move(inner)) {}
  std::size_t size() const override { return inner_->size(); }
  const std::vector<std::string>& names() const override { return inner_->names(); }
  Status Open() override { return inner_->Open(); }
  Status Enable() override {
    if (slow) std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    return inner_->Enable();
  }
  Status Disable() override { return inner_->Disable(); }
  Status ResetFaults() override { return inner_->ResetFaults(); }
  Status Read(std::vector<JointState>* s) override { return inner_->Read(s); }
  Status Write(const std::vector<double>& t) override { return inner_->Write(t); }
  void Close() override { inner_->Close(); }
  IdealJointBus* ideal() { return dynamic_cast<IdealJointBus*>(inner_.get()); }
  std::atomic<bool> slow{false};

 private:
  std::unique_ptr<JointBus> inner_;
};

TEST(Daemon, KeepsPublishingItsStatusWhileARecoveryRestartsTheDrives) {
  const fs::path root = TempDir("slowrecover");
  DaemonConfig config = TestConfig(root);
  DaemonParts parts = MakeParts(config);
  auto slow = std::make_unique<SlowRecoveryBus>(std::move(parts.arm));
  SlowRecoveryBus* arm = slow.get();
  ASSERT_NE(arm->ideal(), nullptr);
  parts.arm = std::move(slow);
  RunningDaemon d(config, std::move(parts));
  ASSERT_TRUE(d.WaitForStatus(
      [](const StatusReport& s) { return s.state == LifecycleState::kActive; }, 5.0));
  arm->ideal()->InjectFault(1, "heartbeat lost");
  ASSERT_TRUE(d.WaitForStatus(
      [](const StatusReport& s) { return s.state == LifecycleState::kError; }, 5.0));
  arm->slow = true;
  d.samples.clear();
  const ScanResult recovered = d.Request({"recover-slow", 3, 0, 0, 0});
  EXPECT_EQ(recovered.status, ResultStatus::kOk) << recovered.message;
  // 1.5 s at 5 status/s: the control loop kept cycling (a blocked loop publishes nothing and
  // starves the systemd watchdog).
  int during = 0;
  for (const ClientSample& s : d.samples) {
    if (s.kind == ClientSample::Kind::kResult && s.result.request_id == "recover-slow") break;
    if (s.kind == ClientSample::Kind::kStatus) ++during;
  }
  EXPECT_GE(during, 4);
  // A second RECOVER while one runs is refused, not queued behind it.
  arm->ideal()->InjectFault(1, "heartbeat lost");
  ASSERT_TRUE(d.WaitForStatus(
      [](const StatusReport& s) { return s.state == LifecycleState::kError; }, 5.0));
  ScanRequest first{"recover-a", 3, 0, 0, 0};
  first.stamp_ns = RealtimeNowNs();
  ASSERT_TRUE(d.Send(first).ok());
  const ScanResult second = d.Request({"recover-b", 3, 0, 0, 0});
  EXPECT_EQ(second.status, ResultStatus::kBusy) << second.message;
  EXPECT_TRUE(d.WaitForStatus(
      [](const StatusReport& s) { return s.state == LifecycleState::kActive; }, 5.0));
}

/// Acquisition that blocks until released or cancelled (a slow or stuck arm).
class BlockingAcquisition : public AcquisitionStep {
 public:
  Status Acquire(const ScanRequest&, const fs::path&, const std::atomic<bool>& cancel) override {
    started = true;
    while (!cancel && !release) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    return cancel ? Status::Error("acquisition: cancelled") : Status::Error("acquisition: test");
  }
  std::pair<int, int> ImageSize() const override { return {64, 48}; }
  std::atomic<bool> started{false}, release{false};
};

TEST(Daemon, RefusesRequestsBeyondTheQueueWithAReason) {
  const fs::path root = TempDir("queue");
  DaemonConfig config = TestConfig(root);
  config.queue_capacity = 1;
  DaemonParts parts = MakeParts(config);
  auto blocking = std::make_unique<BlockingAcquisition>();
  BlockingAcquisition* acq = blocking.get();
  parts.acquisition = std::move(blocking);
  RunningDaemon d(config, std::move(parts));
  // Run "a" (blocks), queue "b", refuse "c".
  ScanRequest a{"a", 0, 0, 0, RealtimeNowNs()};
  std::thread ta([&] { d.Request(a, 10.0); });
  while (!acq->started) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const ScanResult c1 = [&] {
    DdsNode n(testing::UseLoopbackDds());
    ClientEndpoint extra(n);
    EXPECT_TRUE(extra.WaitForDaemon(10.0));
    EXPECT_TRUE(extra.Send({"b", 1, 0, 0, RealtimeNowNs()}).ok());
    EXPECT_TRUE(extra.Send({"c", 1, 0, 0, RealtimeNowNs()}).ok());
    const auto deadline = Clock::now() + std::chrono::seconds(5);
    while (Clock::now() < deadline) {
      for (const ClientSample& s : extra.Poll(0.05)) {
        if (s.kind == ClientSample::Kind::kResult && s.result.request_id == "c") return s.result;
      }
    }
    return ScanResult{};
  }();
  EXPECT_EQ(c1.status, ResultStatus::kBusy);
  EXPECT_NE(c1.message.find("busy with a and the queue is full (1 waiting)"), std::string::npos)
      << c1.message;
  acq->release = true;
  ta.join();
}

TEST(Daemon, ShutdownDuringAScanStopsItDisablesDrivesAndFinalizesQuickly) {
  const fs::path root = TempDir("shutdown");
  DaemonConfig config = TestConfig(root);
  DaemonParts parts = MakeParts(config);
  IdealJointBus* arm = dynamic_cast<IdealJointBus*>(parts.arm.get());
  auto blocking = std::make_unique<BlockingAcquisition>();
  BlockingAcquisition* acq = blocking.get();
  parts.acquisition = std::move(blocking);
  const int domain = testing::UseLoopbackDds();
  DdsNode node(domain);
  Daemon daemon(config, std::move(parts), node, nullptr);
  ASSERT_TRUE(daemon.Start().ok());
  DdsNode client_node(domain);
  ClientEndpoint client(client_node);
  ASSERT_TRUE(client.WaitForDaemon(10.0));
  ASSERT_TRUE(client.Send({"long", 0, 0, 0, RealtimeNowNs()}).ok());
  const auto deadline = Clock::now() + std::chrono::seconds(5);
  while (!acq->started && Clock::now() < deadline) {
    daemon.Cycle();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(acq->started);
  const auto t0 = Clock::now();
  EXPECT_TRUE(daemon.Shutdown(1.5));
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 1.0);
  EXPECT_EQ(daemon.state(), LifecycleState::kFinalized);
  ASSERT_TRUE(arm->Open().ok());  // Close()d: reopen only to read the state
  std::vector<JointState> js;
  arm->Read(&js);
  for (const JointState& j : js) EXPECT_FALSE(j.enabled);
}

}  // namespace
}  // namespace armeye::daemon
