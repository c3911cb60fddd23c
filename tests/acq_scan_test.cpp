// armeye scan end to end: the simulated robot (configs/sim.yaml) scans a door scene; the frames'
// camera positions come from the encoder readings; the scan reads back with armeye info.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "armeye/drivers/arm.hpp"
#include "armeye/io/scan_io.hpp"
#include "cli_runner.hpp"

namespace fs = std::filesystem;
using armeye::testing::Quote;
using armeye::testing::RunCli;
using ::testing::HasSubstr;

namespace {

const fs::path kSource = ARMEYE_SOURCE_DIR;
const fs::path kConfig = kSource / "configs" / "sim.yaml";
const fs::path kScene = kSource / "configs" / "scenes" / "door" / "paint-lever.yaml";

fs::path TempPath(const std::string& name) {
  return fs::temp_directory_path() / ("armeye_acq_" + name + "_" + std::to_string(::getpid()));
}

/// configs/sim.yaml with extra text appended to the simulation section's camera line.
fs::path ConfigVariant(const std::string& name, const std::string& from, const std::string& to) {
  std::ifstream in(kConfig);
  std::string text(std::istreambuf_iterator<char>(in), {});
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  text.replace(at, from.size(), to);
  // Relative paths in a config are relative to it: the tests pass --scene absolute.
  const fs::path p = TempPath(name + ".yaml");
  std::ofstream(p) << text;
  return p;
}

/// Checks a finished scan folder: poses = FK(recorded joints) x hand-eye, 1 cm apart.
void CheckScan(const fs::path& out, std::size_t frames) {
  const armeye::RobotConfig config = armeye::LoadRobotConfig(kConfig, {});
  const armeye::Scan scan = armeye::ReadScan(out);
  ASSERT_EQ(scan.frames.size(), frames);
  for (std::size_t i = 0; i < scan.frames.size(); ++i) {
    const armeye::ScanFrame& f = scan.frames[i];
    ASSERT_TRUE(f.joints_rad && f.stamp_ns) << "frame " << i;
    EXPECT_FALSE(f.gt_depth_m.empty());
    const Eigen::Isometry3d T = config.chain.Forward(*f.joints_rad);
    EXPECT_LT((T.translation() - f.T_base_camera.translation()).norm(), 1e-5) << "frame " << i;
    if (i > 0) {
      const double step_mm =
          (f.T_base_camera.translation() - scan.frames[i - 1].T_base_camera.translation()).norm() *
          1e3;
      EXPECT_NEAR(step_mm, 10.0, 0.5) << "frame " << i;
      EXPECT_GT(*f.stamp_ns, *scan.frames[i - 1].stamp_ns);
    }
  }
}

TEST(ArmeyeScan, IdealArmScansADoorWithEncoderPosesOneCentimetreApart) {
  const fs::path out = TempPath("door");
  fs::remove_all(out);
  const auto r = RunCli("scan --config " + Quote(kConfig) + " --scene " + Quote(kScene) +
                        " --ideal-joints --out " + Quote(out) + " --json --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j.at("ok").get<bool>());
  EXPECT_EQ(j.at("frames_written").get<int>(), 17);
  EXPECT_GE(j.at("spacing_mm").at("min").get<double>(), 9.5);
  EXPECT_LE(j.at("spacing_mm").at("max").get<double>(), 10.5);
  EXPECT_GT(j.at("control").at("cycles").get<int>(), 250);
  EXPECT_DOUBLE_EQ(j.at("control").at("rate_hz").get<double>(), 250.0);
  CheckScan(out, 17);
  const armeye::Scan scan = armeye::ReadScan(out);
  EXPECT_EQ(scan.reference, 8);
  EXPECT_TRUE(scan.incomplete_reason.empty());
  ASSERT_TRUE(scan.gt.handle.has_value());
  EXPECT_TRUE(scan.gt.handle->found);
  EXPECT_FALSE(scan.gt.labels.empty());
  const auto info = RunCli("info --json " + Quote(out));
  ASSERT_EQ(info.exit_code, 0) << info.err;
  const auto ij = nlohmann::json::parse(info.out);
  EXPECT_EQ(ij.at("frames").get<int>(), 17);
  EXPECT_NEAR(ij.at("baseline_mm").at("max").get<double>(), 80.0, 4.0);
  EXPECT_TRUE(ij.at("joints").get<bool>());
  EXPECT_TRUE(ij.at("ground_truth").at("handle").get<bool>());
  fs::remove_all(out);
}

// configs/sim.yaml as it is: joints 1-3 on the virtual CAN bus and 4-5 on Modbus TCP, with
// `armeye sim drives` spawned. On a loaded machine the simulated drives can miss their deadlines;
// then the scan must stop with the joint fault named and keep what it took, never hang.
TEST(ArmeyeScan, SpawnedDrivesScanCompletesOrStopsWithTheJointFaultNamed) {
  const fs::path out = TempPath("drives");
  fs::remove_all(out);
  const auto r = RunCli("scan --config " + Quote(kConfig) + " --scene " + Quote(kScene) +
                        " --out " + Quote(out) + " --json --quiet");
  const auto j = nlohmann::json::parse(r.out);
  const int frames = j.at("frames_written").get<int>();
  if (r.exit_code == 0) {
    EXPECT_EQ(frames, 17);
    EXPECT_LE(j.at("spacing_mm").at("max").get<double>(), 10.5);
    EXPECT_GE(j.at("spacing_mm").at("min").get<double>(), 9.5);
  } else {
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_THAT(r.err,
                ::testing::MatchesRegex(".*joint (waist|shoulder|elbow|wrist_pitch|wrist_roll).*"));
    EXPECT_FALSE(j.at("ok").get<bool>());
  }
  if (frames > 0) CheckScan(out, static_cast<std::size_t>(frames));
  fs::remove_all(out);
}

TEST(ArmeyeScan, MissingFrameStopsTheScanAndKeepsTheFramesTaken) {
  const fs::path cfg =
      ConfigVariant("noframe", "camera: {fps: 15,", "camera: {fail_after_frames: 3, fps: 15,");
  const fs::path out = TempPath("noframe");
  fs::remove_all(out);
  const auto r = RunCli("scan --config " + Quote(cfg) + " --scene " + Quote(kScene) +
                        " --ideal-joints --out " + Quote(out) + " --quiet");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("scan stopped: pose 4/17: capture: sim camera: no frame within"));
  EXPECT_THAT(r.err, HasSubstr("3 frames kept"));
  const armeye::Scan scan = armeye::ReadScan(out);
  EXPECT_EQ(scan.frames.size(), 3u);
  EXPECT_THAT(scan.incomplete_reason, HasSubstr("no frame within"));
  const auto info = RunCli("info " + Quote(out));
  EXPECT_EQ(info.exit_code, 0) << info.err;
  EXPECT_THAT(info.out, HasSubstr("incomplete"));
  fs::remove_all(out);
  fs::remove(cfg);
}

TEST(ArmeyeScan, CameraFaultFileWithUnknownContentStopsTheScanNamingTheFile) {
  const fs::path fault = TempPath("camfault.txt");
  std::ofstream(fault) << "sideways 3\n";
  const fs::path cfg = ConfigVariant("camfault", "camera: {fps: 15,",
                                     "camera: {fault_file: " + fault.string() + ", fps: 15,");
  const fs::path out = TempPath("camfault");
  fs::remove_all(out);
  const auto r = RunCli("scan --config " + Quote(cfg) + " --scene " + Quote(kScene) +
                        " --ideal-joints --out " + Quote(out) + " --quiet");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("pose 1/17: capture: sim camera: fault file " + fault.string() +
                               ": expected 'missing' or 'late <ms>' (0..60000), got 'sideways'"));
  fs::remove_all(out);
  fs::remove(cfg);
  fs::remove(fault);
}

TEST(ArmeyeScan, UnreachableTargetIsRefusedBeforeAnythingMoves) {
  const fs::path cfg = ConfigVariant("far", "target: {position_m: [0.35, 0.0, 0.33]",
                                     "target: {position_m: [1.35, 0.0, 0.33]");
  const fs::path out = TempPath("far");
  fs::remove_all(out);
  const auto r = RunCli("scan --config " + Quote(cfg) + " --scene " + Quote(kScene) +
                        " --ideal-joints --out " + Quote(out) + " --quiet");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("unreachable"));
  EXPECT_FALSE(fs::exists(out / "scan.yaml"));
  fs::remove_all(out);
  fs::remove(cfg);
}

TEST(ArmeyeScan, BadConfigurationIsOneLineNamingTheFileAndKey) {
  const fs::path cfg = ConfigVariant("badkey", "poses: 17", "poses: 17\n  posess: 3");
  const auto r = RunCli("scan --config " + Quote(cfg) + " --out /tmp/never");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr(cfg.string() + ": scanner.posess: unknown key"));
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  fs::remove(cfg);
}

}  // namespace
