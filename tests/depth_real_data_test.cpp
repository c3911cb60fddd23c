// The default depth method on the shared real data, through the library and the CLI.
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "armeye/io/image_io.hpp"
#include "armeye/io/scan_io.hpp"
#include "armeye/perception/depth.hpp"
#include "armeye/perception/depth_metrics.hpp"

namespace armeye {
namespace {

namespace fs = std::filesystem;

fs::path Data(const std::string& name) {
  return fs::path(ARMEYE_SHARED_DATA_DIR) / name;
}

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("armeye_depth_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

/// Runs the CLI, returns the exit code; stdout and stderr go to files in `dir`.
int RunCli(const std::string& args, const fs::path& dir, std::string* out, std::string* err) {
  const std::string cmd = std::string(ARMEYE_CLI) + " " + args + " > " + (dir / "stdout").string() +
                          " 2> " + (dir / "stderr").string() + " < /dev/null";
  const int status = std::system(cmd.c_str());
  auto slurp = [](const fs::path& p) {
    std::ifstream f(p);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  };
  if (out) *out = slurp(dir / "stdout");
  if (err) *err = slurp(dir / "stderr");
  return WEXITSTATUS(status);
}

TEST(DepthOnRealData, MeetsTheMiddleburyBad1TargetOnCones) {
  if (!fs::exists(Data("middlebury2003-cones"))) GTEST_SKIP() << "shared data not found";
  const Scan scan = ReadScan(Data("middlebury2003-cones"));
  const DepthResult r = ReconstructDepth(scan);
  DepthEvalOptions o;
  o.fx_baseline_px_m = RectifiedFxBaseline(scan).value();
  const DepthMetrics m = EvaluateDepth(r.depth_m, scan.ref().gt_depth_m, r.camera, o);
  ASSERT_TRUE(m.bad_disparity.has_value());
  EXPECT_LE(*m.bad_disparity, 0.15);
}

/// The default method's (or `o`'s) metrics on a scan with ground-truth depth.
DepthMetrics Reconstructed(const Scan& scan, const DepthOptions& o = {}) {
  const DepthResult r = ReconstructDepth(scan, o);
  return EvaluateDepth(r.depth_m, scan.ref().gt_depth_m, r.camera);
}

/// The HoloLens targets.
void ExpectHoloLensTargets(const DepthMetrics& m) {
  EXPECT_LE(m.abs_rel, 0.08);
  EXPECT_GE(m.delta_1_25, 0.93);
  EXPECT_GE(m.completeness, 0.8);
}

TEST(DepthOnRealData, MeetsTheHoloLensTargetsOnRef040) {
  if (!fs::exists(Data("holo-000-dev/scans/ref040"))) GTEST_SKIP() << "shared data not found";
  ExpectHoloLensTargets(Reconstructed(ReadScan(Data("holo-000-dev/scans/ref040"))));
}

TEST(DepthOnRealData, GivesRef010sUntexturedCabinetAndWallThePlaneOfTheirEdges) {
  // ref010's cabinet front and wall have under one grey level of contrast: SGM alone estimates
  // them 25-100 % too far (AbsRel 0.120); the plane their textured edges agree on fixes them.
  if (!fs::exists(Data("holo-000-dev/scans/ref010"))) GTEST_SKIP() << "shared data not found";
  const Scan scan = ReadScan(Data("holo-000-dev/scans/ref010"));
  ExpectHoloLensTargets(Reconstructed(scan));
  DepthOptions off;
  off.fill_flat_planes = false;
  EXPECT_GT(Reconstructed(scan, off).abs_rel, 0.1);
}

TEST(DepthOnRealData, DropsRef030sBackWallAtTheEpipolesWhereNoViewResolvesItsDepth) {
  // ref030 walks toward a wall 7-8 m away: the frames' epipoles lie on it, a 10 % change of its
  // depth moves it by under half a pixel in every view, and what SGM carried there is 25-40 %
  // too near (delta 0.908 with it kept).
  if (!fs::exists(Data("holo-000-dev/scans/ref030"))) GTEST_SKIP() << "shared data not found";
  const Scan scan = ReadScan(Data("holo-000-dev/scans/ref030"));
  ExpectHoloLensTargets(Reconstructed(scan));
  DepthOptions off;
  off.depth_resolution_fraction = 0.0;
  EXPECT_LT(Reconstructed(scan, off).delta_1_25, 0.93);
}

TEST(DepthCli, ReconstructWritesEveryOutputAndEvalScoresIt) {
  if (!fs::exists(Data("middlebury2003-teddy"))) GTEST_SKIP() << "shared data not found";
  const fs::path dir = TempDir("cli");
  std::string out, err;
  ASSERT_EQ(RunCli("reconstruct " + Data("middlebury2003-teddy").string() + " --out " +
                       (dir / "rec").string() + " --json",
                   dir, &out, &err),
            0)
      << err;
  const auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j.at("method"), "fast");
  EXPECT_GT(j.at("valid_fraction").get<double>(), 0.9);
  EXPECT_TRUE(j.at("timings_s").contains("sgm"));
  for (const char* f :
       {"depth.png", "confidence.png", "cloud.ply", "depth_color.png", "reconstruct.json"})
    EXPECT_TRUE(fs::exists(dir / "rec" / f)) << f;
  ASSERT_EQ(RunCli("eval depth " + Data("middlebury2003-teddy").string() + " " +
                       (dir / "rec" / "depth.png").string() + " --json",
                   dir, &out, &err),
            0)
      << err;
  const auto e = nlohmann::json::parse(out);
  EXPECT_LE(e.at("bad_disparity").get<double>(), 0.2);
  EXPECT_GT(e.at("completeness").get<double>(), 0.95);
  EXPECT_LT(e.at("abs_rel").get<double>(), 0.05);
}

TEST(DepthCli, RejectsAOneFrameScanWithOneLine) {
  if (!fs::exists(Data("middlebury2003-cones"))) GTEST_SKIP() << "shared data not found";
  Scan scan = ReadScan(Data("middlebury2003-cones"));
  scan.frames.resize(1);
  const fs::path dir = TempDir("one_frame");
  WriteScan(scan, dir / "scan");
  std::string out, err;
  EXPECT_EQ(RunCli("reconstruct " + (dir / "scan").string() + " --out " + (dir / "rec").string(),
                   dir, &out, &err),
            1);
  EXPECT_THAT(err, ::testing::HasSubstr("at least two"));
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1);
  EXPECT_FALSE(fs::exists(dir / "rec" / "depth.png"));
}

TEST(DepthCli, EvalRejectsADepthMapOfTheWrongSize) {
  if (!fs::exists(Data("middlebury2003-cones"))) GTEST_SKIP() << "shared data not found";
  const fs::path dir = TempDir("wrong_size");
  WriteDepthPng(dir / "small.png", cv::Mat(10, 10, CV_32F, cv::Scalar(1.0f)), 0.001);
  std::string out, err;
  EXPECT_EQ(RunCli("eval depth " + Data("middlebury2003-cones").string() + " " +
                       (dir / "small.png").string(),
                   dir, &out, &err),
            1);
  EXPECT_THAT(err, ::testing::HasSubstr("small.png"));
}

}  // namespace
}  // namespace armeye
