// End to end on the simulated robot, as shipped: armeyed with configs/sim.yaml (the robot's
// simulated CANopen and Modbus drives spawned as a process, the simulated camera rendering the
// request mode's scene at the pose the encoders report, acquisition source robot) over loopback
// DDS, driven by `armeye request` and watched by `armeye listen`:
// - a door request gives the handle box within 10 mm of the simulator's truth;
// - an objects request on the tabletop gives a cloud (received over DDS) whose labels agree with
//   the truth on >= 90 % of the true object points (ground-truth depth for the objects: this
//   tests the daemon's segmentation path, not the depth method; docs/daemon.md has both);
// - an object-at-pixel request gives the clicked object (one-click segmentation, ch4);
// - malformed requests get their error and the daemon keeps serving;
// - killing the drives mid-scan publishes the fault, aborts the request and keeps the
//   incomplete scan readable; RECOVER restarts the robot.
// Each test starts its own daemon, is bounded in time and kills every process it started.
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "armeye/io/json.hpp"
#include "armeye/io/ply.hpp"
#include "armeye/io/scan_io.hpp"
#include "cli_runner.hpp"

namespace {

namespace fs = std::filesystem;
using armeye::testing::Child;
using Clock = std::chrono::steady_clock;

fs::path TempDir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("armeye_daemon_sim_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

/// Replaces every occurrence of `from` in *text; fails the test when there is none.
void ReplaceAll(std::string* text, const std::string& from, const std::string& to) {
  std::size_t at = text->find(from);
  ASSERT_NE(at, std::string::npos) << "configs/sim.yaml has no '" << from << "'";
  for (; at != std::string::npos; at = text->find(from, at + to.size())) {
    text->replace(at, from.size(), to);
  }
}

/// configs/sim.yaml as shipped, written into `root` with its relative paths made absolute and the
/// state directory in `root` (and, for the objects test, ground-truth depth for the objects).
fs::path WriteSimConfig(const fs::path& root, bool gt_depth_for_objects) {
  const fs::path configs = fs::path(ARMEYE_SOURCE_DIR) / "configs";
  std::string text = armeye::testing::ReadText(configs / "sim.yaml");
  ReplaceAll(&text, "scene: scenes/", "scene: " + (configs / "scenes").string() + "/");
  ReplaceAll(&text, "segment_params: segment_params.yaml",
             "segment_params: " + (configs / "segment_params.yaml").string());
  ReplaceAll(&text, "state_dir: /var/lib/armeyed", "state_dir: " + (root / "state").string());
  if (gt_depth_for_objects) {
    ReplaceAll(&text, "\n  processing:\n", "\n  processing:\n    objects_depth: ground_truth\n");
  }
  const fs::path cfg = root / "sim.yaml";
  std::ofstream(cfg) << text;
  return cfg;
}

struct Reply {
  int exit_code = -1;
  nlohmann::json json;
  std::string text;
};

Reply Request(const std::string& args) {
  const armeye::testing::CliResult r = armeye::testing::RunCli("request " + args + " --json");
  Reply reply{r.exit_code, nullptr, r.out + r.err};
  if (r.exit_code == 0 || r.exit_code == 3) reply.json = nlohmann::json::parse(r.out);
  return reply;
}

/// The newest rt/armeye/status sample heard within 1.5 s (the daemon publishes at 2 Hz; a
/// late-joining reader first gets the transient-local history), or null.
nlohmann::json LatestStatus() {
  const armeye::testing::CliResult r =
      armeye::testing::RunCli("listen status --duration 1.5 --json");
  if (r.exit_code != 0) return nullptr;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  return j["samples"].empty() ? nlohmann::json() : j["samples"].back()["data"];
}

/// LatestStatus until its state is `state` or timeout_s passed; the last one seen.
nlohmann::json WaitForState(const std::string& state, double timeout_s) {
  nlohmann::json s;
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  do {
    s = LatestStatus();
  } while (!(s.is_object() && s["state"] == state) && Clock::now() < deadline);
  return s;
}

TEST(DaemonSim, DoorRequestOnTheSimulatedRobotGivesTheHandleWithin10mmAndMalformedOnesTheirError) {
  armeye::testing::UseLoopbackDds();
  setenv("ARMEYE_CLI", ARMEYE_CLI, 1);
  const fs::path root = TempDir("door");
  Child daemon({ARMEYED, "--config", WriteSimConfig(root, false).string()}, root / "armeyed.log");

  const auto t0 = Clock::now();
  const Reply door = Request("door --timeout 45 --id door-1");
  const double door_s = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_EQ(door.exit_code, 0) << door.text << armeye::testing::ReadText(root / "armeyed.log");
  ASSERT_EQ(door.json["handles"].size(), 1u) << door.text;
  const fs::path scan_dir = door.json["scan_dir"].get<std::string>();
  const armeye::Scan scan = armeye::ReadScan(scan_dir);
  EXPECT_EQ(scan.frames.size(), 17u);
  EXPECT_TRUE(scan.incomplete_reason.empty());
  ASSERT_TRUE(scan.gt.handle && scan.gt.handle->found) << "the door scene's truth is saved";
  Eigen::Vector3d center;
  for (int k = 0; k < 3; ++k) center[k] = door.json["handles"][0]["center_base_m"][k];
  const double error_m = (center - scan.gt.handle->box.center_m).norm();
  EXPECT_LT(error_m, 0.010) << "centre " << center.transpose() << " truth "
                            << scan.gt.handle->box.center_m.transpose();
  std::cout << "[ measured ] door request " << door_s << " s, handle centre error " << error_m * 1e3
            << " mm\n";
  EXPECT_TRUE(fs::exists(scan_dir / "results/handle.json"));
  EXPECT_TRUE(fs::exists(scan_dir / "results/overlay.png"));
  EXPECT_TRUE(fs::exists(scan_dir / "results/confidence.png"));
  // The daemon finds the handle as `armeye handle` does on the saved scan (the same depth and
  // the same confidence-weighted door fit).
  const fs::path cli_out = root / "cli-handle";
  const armeye::testing::CliResult cli = armeye::testing::RunCli(
      "handle " + scan_dir.string() + " --out " + cli_out.string() + " --json");
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  const nlohmann::json cli_json = nlohmann::json::parse(cli.out);
  Eigen::Vector3d cli_center;
  for (int k = 0; k < 3; ++k) cli_center[k] = cli_json["center_base_m"][k];
  EXPECT_LT((cli_center - center).norm(), 1e-4)
      << "daemon " << center.transpose() << " cli " << cli_center.transpose();

  // Joint states come from the drives' encoders through the robot's control thread.
  const armeye::testing::CliResult joints =
      armeye::testing::RunCli("listen joint_states --count 1 --duration 10 --json");
  ASSERT_EQ(joints.exit_code, 0) << joints.err;
  const nlohmann::json js = nlohmann::json::parse(joints.out);
  ASSERT_EQ(js["samples"].size(), 1u) << joints.out;
  EXPECT_EQ(js["samples"][0]["data"]["name"].size(), 5u);
  EXPECT_EQ(js["samples"][0]["data"]["name"][1], "shoulder");

  const Reply bad_mode = Request("mode 9 --timeout 20");
  ASSERT_EQ(bad_mode.exit_code, 3) << bad_mode.text;
  EXPECT_EQ(bad_mode.json["status"], "REJECTED");
  EXPECT_NE(bad_mode.json["message"].get<std::string>().find("mode 9 is not"), std::string::npos);
  const Reply outside = Request("pixel 700 10 --timeout 20");
  ASSERT_EQ(outside.exit_code, 3) << outside.text;
  EXPECT_EQ(outside.json["status"], "REJECTED");
  EXPECT_NE(outside.json["message"].get<std::string>().find("outside the image (656x491)"),
            std::string::npos)
      << outside.json["message"];
  const Reply bad_id = Request("door --id 'a b' --timeout 20");
  ASSERT_EQ(bad_id.exit_code, 3) << bad_id.text;
  EXPECT_EQ(bad_id.json["status"], "REJECTED");
  const nlohmann::json status = LatestStatus();
  ASSERT_FALSE(status.is_null());
  EXPECT_EQ(status["state"], "active");

  const std::vector<pid_t> drives = armeye::testing::ChildrenOf(daemon.pid());
  EXPECT_FALSE(drives.empty()) << "armeyed spawned the simulated drives";
  double seconds = 0.0;
  EXPECT_EQ(daemon.SignalAndWait(SIGTERM, 2.0, &seconds), 0);
  EXPECT_LT(seconds, 2.0);
}

TEST(DaemonSim, ObjectsRequestOnTheTabletopLabelsAtLeast90PercentOfTheTrueObjectPoints) {
  armeye::testing::UseLoopbackDds();
  setenv("ARMEYE_CLI", ARMEYE_CLI, 1);
  const fs::path root = TempDir("objects");
  Child daemon({ARMEYED, "--config", WriteSimConfig(root, true).string()}, root / "armeyed.log");

  const fs::path cloud_path = root / "objects.ply";
  const Reply objects =
      Request("objects --timeout 45 --id objects-1 --cloud " + cloud_path.string());
  ASSERT_EQ(objects.exit_code, 0) << objects.text
                                  << armeye::testing::ReadText(root / "armeyed.log");
  ASSERT_FALSE(objects.json["objects"].empty());
  const armeye::Scan scan = armeye::ReadScan(objects.json["scan_dir"].get<std::string>());
  ASSERT_FALSE(scan.gt.labels.empty()) << "the tabletop scene's truth is saved";

  // Each received point, projected into the reference view, has a true label there.
  const armeye::PointCloud cloud = armeye::ReadPly(cloud_path);
  ASSERT_EQ(cloud.label.size(), cloud.size());
  ASSERT_EQ(cloud.rgb.size(), cloud.size());
  const Eigen::Isometry3d T_camera_base = scan.ref().T_base_camera.inverse();
  std::map<std::uint32_t, std::map<std::uint16_t, int>> overlap;  // predicted -> true -> points
  std::map<std::uint16_t, int> true_label_of_point;
  std::vector<std::uint16_t> truth(cloud.size(), 0);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p = T_camera_base * cloud.xyz_m[i].cast<double>();
    ASSERT_GT(p.z(), 0.0);
    const int u = static_cast<int>(std::lround(scan.camera.fx * p.x() / p.z() + scan.camera.cx));
    const int v = static_cast<int>(std::lround(scan.camera.fy * p.y() / p.z() + scan.camera.cy));
    ASSERT_TRUE(u >= 0 && v >= 0 && u < scan.camera.width && v < scan.camera.height);
    truth[i] = scan.gt.labels.at<std::uint16_t>(v, u);
    ++overlap[cloud.label[i]][truth[i]];
  }
  // Every predicted object stands for the true label it overlaps most (background included).
  std::map<std::uint32_t, std::uint16_t> match;
  for (const auto& [predicted, counts] : overlap) {
    int best = -1;
    for (const auto& [t, n] : counts) {
      if (n > best) {
        best = n;
        match[predicted] = t;
      }
    }
  }
  int agree = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    agree += truth[i] != 0 && match[cloud.label[i]] == truth[i];
  }
  // The true object points: the truth's object pixels with ground-truth depth.
  const cv::Mat& gt_depth = scan.ref().gt_depth_m;
  int object_points = 0;
  for (int v = 0; v < scan.gt.labels.rows; ++v) {
    for (int u = 0; u < scan.gt.labels.cols; ++u) {
      const float d = gt_depth.at<float>(v, u);
      object_points += scan.gt.labels.at<std::uint16_t>(v, u) != 0 && d > 0.0f && std::isfinite(d);
    }
  }
  ASSERT_GT(object_points, 1000);
  const double agreement = static_cast<double>(agree) / object_points;
  std::cout << "[ measured ] objects request: " << objects.json["objects"].size() << " objects, "
            << cloud.size() << " points, labels agree on " << agreement * 100.0 << " % of "
            << object_points << " true object points, " << objects.json["seconds"] << " s\n";
  EXPECT_GE(agreement, 0.90);
  EXPECT_TRUE(
      fs::exists(fs::path(objects.json["scan_dir"].get<std::string>()) / "results/overlay.png"));

  double seconds = 0.0;
  EXPECT_EQ(daemon.SignalAndWait(SIGTERM, 2.0, &seconds), 0);
}

TEST(DaemonSim, ObjectAtPixelRequestOnTheTabletopGivesTheClickedObject) {
  armeye::testing::UseLoopbackDds();
  setenv("ARMEYE_CLI", ARMEYE_CLI, 1);
  const fs::path root = TempDir("pixel");
  Child daemon({ARMEYED, "--config", WriteSimConfig(root, true).string()}, root / "armeyed.log");

  // A pixel on the sphere of clutter-1 as configs/sim.yaml's objects view shows it (the test
  // checks in the saved truth that it is on an object).
  const int u = 200, v = 290;
  const fs::path cloud_path = root / "object.ply";
  const Reply r = Request("pixel " + std::to_string(u) + " " + std::to_string(v) +
                          " --timeout 45 --id pixel-1 --cloud " + cloud_path.string());
  ASSERT_EQ(r.exit_code, 0) << r.text << armeye::testing::ReadText(root / "armeyed.log");
  ASSERT_EQ(r.json["objects"].size(), 1u) << r.text;
  const armeye::Scan scan = armeye::ReadScan(r.json["scan_dir"].get<std::string>());
  const std::uint16_t clicked = scan.gt.labels.at<std::uint16_t>(v, u);
  ASSERT_NE(clicked, 0) << "the seed pixel is on an object in the truth";
  const int true_pixels = cv::countNonZero(scan.gt.labels == clicked);

  const armeye::PointCloud cloud = armeye::ReadPly(cloud_path);
  const Eigen::Isometry3d T_camera_base = scan.ref().T_base_camera.inverse();
  int on_object = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p = T_camera_base * cloud.xyz_m[i].cast<double>();
    const int pu = static_cast<int>(std::lround(scan.camera.fx * p.x() / p.z() + scan.camera.cx));
    const int pv = static_cast<int>(std::lround(scan.camera.fy * p.y() / p.z() + scan.camera.cy));
    if (pu >= 0 && pv >= 0 && pu < scan.camera.width && pv < scan.camera.height) {
      on_object += scan.gt.labels.at<std::uint16_t>(pv, pu) == clicked;
    }
  }
  const double precision = cloud.size() ? static_cast<double>(on_object) / cloud.size() : 0.0;
  const double recall = static_cast<double>(on_object) / true_pixels;
  std::cout << "[ measured ] object at pixel (ch4): " << cloud.size() << " points, precision "
            << precision << ", recall " << recall << ", " << r.json["seconds"] << " s\n";
  EXPECT_GE(precision, 0.9);
  EXPECT_GE(recall, 0.9);

  double seconds = 0.0;
  EXPECT_EQ(daemon.SignalAndWait(SIGTERM, 2.0, &seconds), 0);
}

TEST(DaemonSim, KillingTheDrivesMidScanPublishesTheFaultAndKeepsTheIncompleteScan) {
  armeye::testing::UseLoopbackDds();
  setenv("ARMEYE_CLI", ARMEYE_CLI, 1);
  const fs::path root = TempDir("fault");
  Child daemon({ARMEYED, "--config", WriteSimConfig(root, false).string()}, root / "armeyed.log");
  Child request({ARMEYE_CLI, "request", "door", "--json", "--timeout", "45", "--id", "fault-1"},
                root / "request.json");

  // Wait until the scan has taken two frames, then kill the drives under it.
  const fs::path scans = root / "state" / "scans";
  bool scanning = false;
  for (const auto deadline = Clock::now() + std::chrono::seconds(40);
       !scanning && Clock::now() < deadline;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(scans, ec)) {
      scanning = scanning || fs::exists(e.path() / "images" / "0001.png");
    }
  }
  ASSERT_TRUE(scanning) << armeye::testing::ReadText(root / "armeyed.log");
  const std::vector<pid_t> drives = armeye::testing::ChildrenOf(daemon.pid());
  ASSERT_FALSE(drives.empty());
  for (pid_t d : drives) kill(d, SIGKILL);

  ASSERT_EQ(request.Wait(40.0), 3) << armeye::testing::ReadText(root / "request.json");
  const nlohmann::json result =
      nlohmann::json::parse(armeye::testing::ReadText(root / "request.json"));
  EXPECT_EQ(result["status"], "ABORTED");
  const std::string message = result["message"];
  EXPECT_NE(message.find("frames kept"), std::string::npos) << message;
  const armeye::Scan partial = armeye::ReadScan(result["scan_dir"].get<std::string>());
  EXPECT_FALSE(partial.incomplete_reason.empty());
  EXPECT_GE(partial.frames.size(), 2u);
  EXPECT_LT(partial.frames.size(), 17u);
  std::cout << "[ measured ] drives killed mid-scan: " << partial.frames.size() << " frames kept, "
            << message << "\n";

  const nlohmann::json status = WaitForState("error", 10.0);
  ASSERT_FALSE(status.is_null());
  EXPECT_EQ(status["state"], "error");
  EXPECT_FALSE(status["fault"].get<std::string>().empty());
  EXPECT_GE(status["faults"].get<int>(), 1) << status.dump();

  const Reply refused = Request("door --timeout 20");
  EXPECT_EQ(refused.exit_code, 3);
  EXPECT_NE(refused.text.find("send RECOVER"), std::string::npos) << refused.text;
  // RECOVER restarts the robot: new simulated drives, enabled again.
  const Reply recovered = Request("recover --timeout 30");
  EXPECT_EQ(recovered.exit_code, 0) << recovered.text;
  const nlohmann::json after = WaitForState("active", 10.0);
  ASSERT_FALSE(after.is_null());
  EXPECT_EQ(after["state"], "active");

  double seconds = 0.0;
  EXPECT_EQ(daemon.SignalAndWait(SIGTERM, 2.0, &seconds), 0);
  EXPECT_LT(seconds, 2.0);
}

}  // namespace
