// The fault campaign (armeye sim campaign) end to end: the simulated drives, armeyed on them over
// loopback DDS, and a short campaign with drive faults mid-scan (one needing a CiA 402 fault
// reset), a killed drive process, Modbus garbage, CAN bus-off, a missing camera frame, malformed
// requests and DDS readers joining and leaving. Every check of the campaign must hold. The bus
// timeouts are widened as in daemon_sim_test (a loaded 2-core CI host otherwise starves the 20 ms
// Modbus timeout); the campaign measures detection against whatever the configuration says.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"

namespace {

namespace fs = std::filesystem;

nlohmann::json RunCampaign(const std::string& scenarios, int runs, const fs::path& work) {
  armeye::testing::UseLoopbackDds();
  fs::remove_all(work);
  // Built piecewise: GCC 12 warns (-Wrestrict, falsely) on operator+ chains inlined here.
  std::string args = "sim campaign --config ";
  args += '\'';
  args += (fs::path(ARMEYE_SOURCE_DIR) / "configs/sim.yaml").string();
  args += '\'';
  args += " --runs " + std::to_string(runs);
  args += " --seed 7 --scenarios " + scenarios;
  args += " --request-timeout 90 --work-dir '";
  args += work.string();
  args += '\'';
  args += " --json";
  const armeye::testing::CliResult r = armeye::testing::RunCli(args);
  EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 2) << r.err;
  if (r.out.empty()) return nullptr;
  return nlohmann::json::parse(r.out);
}

TEST(SimCampaign, DriveFaultsMidScanAreReportedStoppedAndRecoveredWithoutLosingTheScan) {
  const fs::path work = fs::temp_directory_path() / ("armeye_campaign_" + std::to_string(getpid()));
  // One run of each: a drive fault, one that needs a fault reset (EMCY), a killed drive
  // process, garbage on Modbus, bus-off, a missing camera frame, bad requests, DDS churn.
  const nlohmann::json j = RunCampaign(
      "silent_heartbeat,emcy,kill_drives,modbus_garbage,bus_off,camera_missing,malformed,dds_churn",
      8, work);
  ASSERT_FALSE(j.is_null());
  std::cout << "[ measured ] " << j.dump() << "\n";
  EXPECT_EQ(j["runs"], 8);
  EXPECT_EQ(j["faults_injected"], 6);
  EXPECT_EQ(j["malformed_rejected"], 4);
  EXPECT_GT(j["dds_readers_joined"], 0);
  EXPECT_EQ(j["crashes"], 0);
  EXPECT_EQ(j["hangs"], 0);
  EXPECT_EQ(j["lost_scans"], 0);
  EXPECT_EQ(j["faults_reported"], j["faults_injected"]);
  EXPECT_EQ(j["recovered"], j["faults_injected"]);
  EXPECT_TRUE(j["failures"].empty()) << j["failures"].dump(2);
  fs::remove_all(work);
}

TEST(SimCampaign, RefusesAConfigurationItCannotRead) {
  const armeye::testing::CliResult r =
      armeye::testing::RunCli("sim campaign --config /nonexistent/sim.yaml --runs 1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("/nonexistent/sim.yaml"), std::string::npos) << r.err;
}

}  // namespace
