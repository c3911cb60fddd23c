// armeye segment / eval segment end to end on a real RGB-D frame, and their error lines.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "armeye/io/image_io.hpp"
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
