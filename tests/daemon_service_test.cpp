// armeyed as a process: start-up validation, requests over loopback DDS from `armeye request`,
// `armeye listen`, and SIGTERM. Every child process is killed when a test ends.
#include <signal.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "../daemon/src/daemon_test_scan.hpp"
#include "cli_runner.hpp"

namespace {

namespace fs = std::filesystem;
using armeye::testing::Child;
using armeye::testing::UseLoopbackDds;

struct Output {
  int exit_code = -1;
  std::string out;  ///< stdout, then stderr after a line "--- stderr" when it failed (exit 1)
};

Output RunCli(const std::string& args) {
  const armeye::testing::CliResult r = armeye::testing::RunCli(args);
  Output o{r.exit_code, r.out};
  if (o.exit_code == 1) o.out += "--- stderr\n" + r.err;
  return o;
}

fs::path TempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("armeye_daemon_service_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

fs::path WriteConfig(const fs::path& root) {
  armeye::WriteScan(armeye::daemon::testing::MakeDoorScan(), root / "recorded");
  const fs::path cfg = root / "daemon.yaml";
  std::ofstream(cfg) << "daemon:\n"
                        "  state_dir: state\n"
                        "  control_rate_hz: 50\n"
                        "  scan_budget: {max_scans: 3, max_megabytes: 100}\n"
                        "  arm: {driver: ideal, joints: [j1, j2, j3, j4, j5]}\n"
                        "  acquisition: {source: replay, replay_scan: recorded}\n"
                        "  processing: {depth: ground_truth, handle: ground_truth, "
                        "objects: ground_truth, object_at_pixel: objects}\n"
                        "dds: {frame_id: base_link}\n";
  return cfg;
}

TEST(DaemonService, StartupRejectsABadConfigurationWithOneLinePerKey) {
  const fs::path root = TempDir("badconfig");
  const fs::path cfg = root / "bad.yaml";
  std::ofstream(cfg) << "daemon:\n  queue_capacity: -3\n  scan_budget: {max_scans: 0}\n"
                        "  acquisition: {source: camera}\n";
  const std::string cmd = std::string(ARMEYED) + " --config " + cfg.string() + " 2>&1";
  std::FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  while (std::fgets(buf.data(), buf.size(), p)) out += buf.data();
  const int status = pclose(p);
  EXPECT_EQ(WEXITSTATUS(status), 1);
  EXPECT_NE(out.find("bad.yaml: daemon.queue_capacity: must be in [0, 64], got -3\n"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("daemon.scan_budget.max_scans: must be >= 1, got 0\n"), std::string::npos);
  EXPECT_NE(out.find("daemon.acquisition.source: 'camera'"), std::string::npos);
  EXPECT_NE(out.find("daemon.state_dir: not set"), std::string::npos);
}

TEST(DaemonService, ServesRequestsFromTheCliOverDdsAndExitsCleanlyOnSigterm) {
  UseLoopbackDds();
  const fs::path root = TempDir("serve");
  const fs::path cfg = WriteConfig(root);
  Child daemon({ARMEYED, "--config", cfg.string()}, root / "armeyed.log");

  const Output door = RunCli("request door --json --timeout 20 --id door-1");
  ASSERT_EQ(door.exit_code, 0) << door.out;
  const nlohmann::json j = nlohmann::json::parse(door.out);
  EXPECT_EQ(j["request_id"], "door-1");
  EXPECT_EQ(j["status"], "OK");
  ASSERT_EQ(j["handles"].size(), 1u);
  const armeye::HandleTruth truth = *armeye::daemon::testing::MakeDoorScan().gt.handle;
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(j["handles"][0]["center_base_m"][k].get<double>(), truth.box.center_m[k], 1e-6);
    EXPECT_NEAR(j["handles"][0]["size_m"][k].get<double>(), truth.box.size_m[k], 1e-6);
  }
  EXPECT_TRUE(fs::exists(fs::path(j["scan_dir"].get<std::string>()) / "scan.yaml"));
  EXPECT_EQ(fs::path(j["scan_dir"].get<std::string>()).parent_path(), root / "state" / "scans");

  const Output objects = RunCli("request objects --json --timeout 20");
  ASSERT_EQ(objects.exit_code, 0) << objects.out;
  const nlohmann::json o = nlohmann::json::parse(objects.out);
  ASSERT_EQ(o["objects"].size(), 2u);
  EXPECT_EQ(o["objects"][0]["points"], 160);
  EXPECT_EQ(o["objects"][1]["points"], 100);

  const Output bad = RunCli("request mode 9 --json --timeout 20");
  ASSERT_EQ(bad.exit_code, 3) << bad.out;
  const nlohmann::json b = nlohmann::json::parse(bad.out);
  EXPECT_EQ(b["status"], "REJECTED");
  EXPECT_NE(b["message"].get<std::string>().find("mode 9 is not"), std::string::npos);

  const Output outside = RunCli("request pixel 64 0 --json --timeout 20");
  ASSERT_EQ(outside.exit_code, 3) << outside.out;
  EXPECT_EQ(nlohmann::json::parse(outside.out)["status"], "REJECTED");

  const Output status = RunCli("listen status --count 1 --json --duration 10");
  ASSERT_EQ(status.exit_code, 0);
  const nlohmann::json s = nlohmann::json::parse(status.out);
  ASSERT_EQ(s["samples"].size(), 1u);
  EXPECT_EQ(s["samples"][0]["data"]["state"], "active");
  EXPECT_EQ(s["samples"][0]["data"]["requests"]["received"], 4);

  // Four requests made two scans; budget of three keeps them all. Two more prune the oldest.
  ASSERT_EQ(RunCli("request door --timeout 20").exit_code, 0);
  ASSERT_EQ(RunCli("request door --timeout 20").exit_code, 0);
  int scans = 0;
  for (const auto& e : fs::directory_iterator(root / "state" / "scans")) scans += e.is_directory();
  EXPECT_EQ(scans, 3);

  double seconds = 0;
  EXPECT_EQ(daemon.SignalAndWait(SIGTERM, 2.0, &seconds), 0);
  EXPECT_LT(seconds, 2.0);
  const std::string text = armeye::testing::ReadText(root / "armeyed.log");
  EXPECT_NE(text.find("state finalized"), std::string::npos) << text;
}

}  // namespace
