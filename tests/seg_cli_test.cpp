// armeye segment / eval segment end to end on a real RGB-D frame, and their error lines.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "armeye/io/image_io.hpp"
#include "armeye/io/scan_io.hpp"
#include "cli_runner.hpp"

namespace armeye {
namespace {

namespace fs = std::filesystem;
using testing::Quote;
using testing::RunCli;

const fs::path kUois = fs::path(ARMEYE_SHARED_DATA_DIR) / "uois-tabletop-rgbd";

TEST(SegmentCli, SegmentsARealRgbdFrameAndScoresItsOwnLabelsPerfectly) {
  const fs::path out = fs::temp_directory_path() / ("seg_cli_" + std::to_string(::getpid()));
  const auto r = RunCli("segment --rgb " + Quote(kUois / "rgb_0002.png") + " --depth-mm " +
                        Quote(kUois / "depth_0002.png") + " --camera " +
                        Quote(kUois / "camera.yaml") + " --out " + Quote(out) + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_GT(j["objects"].size(), 0u);
  for (const char* f : {"labels.png", "overlay.png", "seeds.png", "objects.json", "object_1.ply"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  const cv::Mat labels = ReadLabelsPng(out / "labels.png");
  EXPECT_EQ(labels.cols, 640);
  const auto e = RunCli("eval segment " + Quote(out / "labels.png") + " " +
                        Quote(out / "labels.png") + " --json");
  ASSERT_EQ(e.exit_code, 0) << e.err;
  const auto s = nlohmann::json::parse(e.out);
  EXPECT_DOUBLE_EQ(s["mean_f1"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(s["detection"]["recall"].get<double>(), 1.0);
  fs::remove_all(out);
}

TEST(SegmentCli, NamesTheBadInputInOneLine) {
  const fs::path out = fs::temp_directory_path() / ("seg_cli_bad_" + std::to_string(::getpid()));
  auto r = RunCli("segment --rgb " + Quote(kUois / "rgb_0002.png") + " --depth-mm " +
                  Quote(kUois / "no_such.png") + " --camera " + Quote(kUois / "camera.yaml") +
                  " --out " + Quote(out));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no_such.png"), std::string::npos) << r.err;
  fs::create_directories(out);
  { std::ofstream(out / "params.yaml") << "T: 0.1\nbogus_key: 3\n"; }
  r = RunCli("segment --rgb " + Quote(kUois / "rgb_0002.png") + " --depth-mm " +
             Quote(kUois / "depth_0002.png") + " --camera " + Quote(kUois / "camera.yaml") +
             " --params " + Quote(out / "params.yaml") + " --out " + Quote(out));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("bogus_key"), std::string::npos) << r.err;
  r = RunCli("eval segment " + Quote(kUois / "depth_0002.png") + " " + Quote(out / "nothing.png"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("nothing.png"), std::string::npos) << r.err;
  fs::remove_all(out);
}

// `segment <scan> --depth d.png --confidence c.png`: the confidence reaches the seeds (a
// confidence of 0 everywhere seeds nothing), and is refused without --depth or at the wrong size.
TEST(SegmentCli, UsesTheDepthsConfidenceAndChecksIt) {
  const fs::path root = fs::temp_directory_path() / ("seg_cli_conf_" + std::to_string(::getpid()));
  fs::remove_all(root);
  Scan scan;  // one frame of the real RGB-D data at half size as a scan folder
  scan.name = "uois_2";
  scan.source = "seg_cli_test";
  scan.camera.width = 320;  // ../shared/data/uois-tabletop-rgbd/camera.yaml, halved
  scan.camera.height = 240;
  scan.camera.fx = 612.937 / 2;
  scan.camera.fy = 613.173 / 2;
  scan.camera.cx = (322.549 + 0.5) / 2 - 0.5;
  scan.camera.cy = (248.158 + 0.5) / 2 - 0.5;
  ScanFrame f;
  cv::resize(ReadImage8(kUois / "rgb_0002.png"), f.image, scan.camera.size(), 0, 0, cv::INTER_AREA);
  cv::resize(ReadDepthPng(kUois / "depth_0002.png", 0.001), f.gt_depth_m, scan.camera.size(), 0, 0,
             cv::INTER_NEAREST);
  scan.frames.push_back(f);
  WriteScan(scan, root / "scan");
  WriteDepthPng(root / "depth.png", f.gt_depth_m, scan.depth_unit_m);
  WriteConfidencePng(root / "zero.png", cv::Mat(scan.camera.size(), CV_32F, cv::Scalar(0.0f)));
  WriteConfidencePng(root / "one.png", cv::Mat(scan.camera.size(), CV_32F, cv::Scalar(1.0f)));
  WriteConfidencePng(root / "small.png", cv::Mat(10, 12, CV_32F, cv::Scalar(1.0f)));
  const std::string base =
      "segment " + Quote(root / "scan") + " --out " + Quote(root / "out") + " --json";
  const std::string depth = " --depth " + Quote(root / "depth.png");
  auto r = RunCli(base + " --confidence " + Quote(root / "one.png"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("--confidence needs --depth"), std::string::npos) << r.err;
  r = RunCli(base + depth + " --confidence " + Quote(root / "small.png"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("small.png: 12x10 confidence, the depth is 320x240"), std::string::npos)
      << r.err;
  r = RunCli(base + depth + " --confidence " + Quote(root / "one.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_GT(nlohmann::json::parse(r.out)["objects"].size(), 0u);
  r = RunCli(base + depth + " --confidence " + Quote(root / "zero.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["objects"].size(), 0u);
  fs::remove_all(root);
}

TEST(SegmentCli, ChecksTheSeedMethodAndParameterOverridesInOneLine) {
  const fs::path out = fs::temp_directory_path() / ("seg_cli_set_" + std::to_string(::getpid()));
  const std::string frame = "segment --rgb " + Quote(kUois / "rgb_0002.png") + " --depth-mm " +
                            Quote(kUois / "depth_0002.png") + " --camera " +
                            Quote(kUois / "camera.yaml") + " --out " + Quote(out);
  auto r = RunCli(frame + " --set no_such_key=1");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no_such_key"), std::string::npos) << r.err;
  r = RunCli(frame + " --set plane_neck_ratio=abc");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("not a number"), std::string::npos) << r.err;
  r = RunCli(frame + " --set plane_inlier_m=0");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("plane_inlier_m"), std::string::npos) << r.err;
  r = RunCli(frame + " --seeds watershed");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_FALSE(fs::exists(out / "labels.png"));
  fs::remove_all(out);
}

}  // namespace
}  // namespace armeye
