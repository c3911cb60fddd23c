// armeye segment --seed and armeye eval segment-suite end to end: outputs, JSON, and the one-line
// errors for bad seeds.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "armeye/io/image_io.hpp"
#include "cli_runner.hpp"

namespace armeye {
namespace {

namespace fs = std::filesystem;
using testing::Quote;
using testing::RunCli;

// An RGB-D frame: a red box 5 cm high on a grey table 0.8 m below the camera; no depth in the
// top-left 30 x 30 px.
struct Frame {
  fs::path dir;
  std::string args;  // --rgb ... --depth-mm ... --camera ...
};

Frame MakeFrame(const std::string& tag) {
  Frame f;
  f.dir = fs::temp_directory_path() / ("seg_oneclick_" + tag + "_" + std::to_string(::getpid()));
  fs::create_directories(f.dir);
  cv::Mat rgb(180, 240, CV_8UC3);
  cv::randn(rgb, cv::Scalar(110, 110, 110), cv::Scalar(6, 6, 6));
  cv::Mat depth(180, 240, CV_16U, cv::Scalar(800));
  const cv::Rect box(90, 60, 60, 50);
  rgb(box).setTo(cv::Scalar(40, 60, 200));
  depth(box).setTo(750);
  depth(cv::Rect(0, 0, 30, 30)).setTo(0);
  WriteImage(f.dir / "rgb.png", rgb);
  WriteImage(f.dir / "depth.png", depth);
  std::ofstream(f.dir / "camera.yaml") << "width: 240\nheight: 180\nfx: 300\nfy: 300\ncx: 119.5\n"
                                          "cy: 89.5\n";
  f.args = "--rgb " + Quote(f.dir / "rgb.png") + " --depth-mm " + Quote(f.dir / "depth.png") +
           " --camera " + Quote(f.dir / "camera.yaml");
  return f;
}

TEST(SegmentSeedCli, WritesTheClickedObjectWithMatricesAndHistory) {
  const Frame f = MakeFrame("ok");
  const fs::path out = f.dir / "out";
  const auto r = RunCli("segment " + f.args + " --seed 120,85 --out " + Quote(out) + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["method"], "ch4");
  EXPECT_GT(j["pixels"].get<int>(), 2500);
  EXPECT_LT(j["pixels"].get<int>(), 3500);
  EXPECT_EQ(j["metrics"]["concave"].size(), 4u);
  EXPECT_FALSE(j["iterations"].empty());
  EXPECT_TRUE(j.contains("outcome"));
  for (const char* file : {"labels.png", "overlay.png", "object_1.ply", "object.json"}) {
    EXPECT_TRUE(fs::exists(out / file)) << file;
  }
  const cv::Mat labels = ReadLabelsPng(out / "labels.png");
  EXPECT_EQ(labels.at<std::uint16_t>(85, 120), 1);
  EXPECT_EQ(labels.at<std::uint16_t>(170, 10), 0);
  const auto b = RunCli("segment " + f.args + " --seed 120,85 --method bk2010 --out " +
                        Quote(f.dir / "bk") + " --json");
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_EQ(nlohmann::json::parse(b.out)["method"], "bk2010");
  fs::remove_all(f.dir);
}

TEST(SegmentSeedCli, NamesABadSeedInOneLine) {
  const Frame f = MakeFrame("bad");
  const std::string out = " --out " + Quote(f.dir / "out");
  auto expect_error = [&](const std::string& seed, const std::string& needle) {
    const auto r = RunCli("segment " + f.args + " --seed " + seed + out);
    EXPECT_EQ(r.exit_code, 1) << seed;
    EXPECT_NE(r.err.find(needle), std::string::npos) << seed << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  };
  expect_error("12", "expected U,V");
  expect_error("a,3", "expected U,V");
  expect_error("3,4x", "expected U,V");
  expect_error("240,10", "outside the 240x180 image");
  expect_error("-1,10", "outside the 240x180 image");
  expect_error("10,10", "no valid depth");
  EXPECT_FALSE(fs::exists(f.dir / "out" / "labels.png"));
  fs::remove_all(f.dir);
}

TEST(EvalSegmentSuiteCli, ScoresEveryObjectOfARenderedScene) {
  const fs::path dir = fs::temp_directory_path() / ("seg_suite_" + std::to_string(::getpid()));
  const fs::path scene = fs::path(ARMEYE_SOURCE_DIR) / "configs/scenes/tabletop/single-box.yaml";
  auto r = RunCli("sim render " + Quote(scene) + " --out " + Quote(dir / "single-box"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunCli("eval segment-suite " + Quote(dir) +
             " --seeds innermost --depth gt --methods ch4 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["objects"].size(), 1u);
  EXPECT_EQ(j["methods"]["ch4"]["objects"], 1);
  EXPECT_GT(j["methods"]["ch4"]["f1"]["mean"].get<double>(), 0.8);
  EXPECT_FALSE(j["methods"].contains("bk2010"));
  const auto& o = j["objects"][0];
  EXPECT_EQ(o["ch4"]["f1"], j["methods"]["ch4"]["f1"]["mean"]);
  r = RunCli("eval segment-suite " + Quote(dir) + " --seeds random");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("innermost"), std::string::npos) << r.err;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace armeye
