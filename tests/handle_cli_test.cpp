// End to end: `armeye handle`, `armeye eval handle` and `armeye eval handle-suite` on scan folders
// written from exactly ray-cast door scenes.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "../perception/src/handle_test_scene.hpp"
#include "armeye/io/image_io.hpp"
#include "armeye/io/json.hpp"
#include "armeye/io/ply.hpp"
#include "armeye/io/scan_io.hpp"

namespace fs = std::filesystem;
using ::testing::HasSubstr;

namespace armeye {
namespace {

struct CliResult {
  int code = -1;
  std::string out, err;
};

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class HandleCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("armeye_handle_cli_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    test_scene::DoorSceneParams lever;
    WriteSceneScan(test_scene::MakeDoorScene(lever), "lever", root_ / "suite" / "lever");
    test_scene::DoorSceneParams knob;
    knob.lever = false;
    knob.door_yaw_rad = -0.7;
    WriteSceneScan(test_scene::MakeDoorScene(knob), "knob", root_ / "suite" / "knob");
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }

  static void WriteSceneScan(const test_scene::DoorScene& scene, const std::string& name,
                             const fs::path& dir) {
    Scan s;
    s.name = name;
    s.source = "handle_cli_test ray-cast door scene";
    s.depth_unit_m = 0.0001;
    s.camera = scene.camera;
    ScanFrame f;
    f.image = scene.RenderImage();
    f.T_base_camera = scene.T_base_camera;
    f.gt_depth_m = scene.RenderDepth();
    s.frames.push_back(f);
    HandleTruth h;
    h.found = true;
    h.box = scene.HandleTruth();
    s.gt.handle = h;
    WriteScan(s, dir);
  }

  static CliResult Cli(const std::string& args) {
    static int n = 0;
    const fs::path out = root_ / ("stdout_" + std::to_string(n));
    const fs::path err = root_ / ("stderr_" + std::to_string(n++));
    const std::string cmd =
        std::string(ARMEYE_CLI) + " " + args + " >" + out.string() + " 2>" + err.string();
    const int status = std::system(cmd.c_str());
    CliResult r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = Slurp(out);
    r.err = Slurp(err);
    return r;
  }

  static fs::path root_;
};

fs::path HandleCli::root_;

TEST_F(HandleCli, HandleWritesItsOutputsAndScoresAgainstTheTruth) {
  const fs::path scan = root_ / "suite" / "lever";
  const fs::path out = root_ / "out_lever";
  const CliResult r =
      Cli("handle " + scan.string() + " --out " + out.string() + " --gt-depth --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "found");
  EXPECT_TRUE(j["found"].get<bool>());
  EXPECT_GT(j["vs_truth"]["iou"].get<double>(), 0.8);
  EXPECT_LT(j["vs_truth"]["center_error_mm"].get<double>(), 3.0);
  EXPECT_GT(j["confidence"]["separation_m"].get<double>(), 0.02);
  ASSERT_TRUE(fs::exists(out / "overlay.png"));
  // handle.json follows the box schema (HandleFromJson reads it) and has the extensions.
  const HandleTruth back = ReadHandleJson(out / "handle.json");
  EXPECT_TRUE(back.found);
  const nlohmann::json file = ReadJsonFile(out / "handle.json");
  EXPECT_EQ(file["door_normal_base"].size(), 3u);
  EXPECT_EQ(file["depth_source"], "ground truth");
  const PointCloud cloud = ReadPly(out / "handle.ply");
  EXPECT_EQ(static_cast<int>(cloud.size()), file["n_points"].get<int>());
  EXPECT_EQ(cloud.rgb.size(), cloud.size());

  // The same scan from a depth PNG gives the same box (to the PNG's 0.1 mm quantisation).
  const Scan s = ReadScan(scan);
  WriteDepthPng(root_ / "lever_depth.png", s.ref().gt_depth_m, s.depth_unit_m);
  const CliResult r2 = Cli("handle " + scan.string() + " --out " + (root_ / "out_png").string() +
                           " --depth " + (root_ / "lever_depth.png").string() + " --json");
  ASSERT_EQ(r2.code, 0) << r2.err;
  const nlohmann::json j2 = nlohmann::json::parse(r2.out);
  EXPECT_NEAR(j2["center_base_m"][0].get<double>(), j["center_base_m"][0].get<double>(), 5e-4);
  EXPECT_EQ(j2["confidence"]["n_door_fit_points"], j2["n_finite_points"]);  // no confidence

  // With its confidence.png only the confident points (here the left half) fit the door line.
  cv::Mat confidence(s.camera.height, s.camera.width, CV_32F, cv::Scalar(0.0f));
  confidence.colRange(0, s.camera.width / 2).setTo(1.0f);
  WriteConfidencePng(root_ / "lever_confidence.png", confidence);
  const CliResult r3 = Cli("handle " + scan.string() + " --out " + (root_ / "out_conf").string() +
                           " --depth " + (root_ / "lever_depth.png").string() + " --confidence " +
                           (root_ / "lever_confidence.png").string() + " --json");
  ASSERT_EQ(r3.code, 0) << r3.err;
  const nlohmann::json j3 = nlohmann::json::parse(r3.out);
  const cv::Mat finite = s.ref().gt_depth_m == s.ref().gt_depth_m;  // not NaN
  EXPECT_EQ(j3["confidence"]["n_door_fit_points"].get<int>(),
            cv::countNonZero(finite.colRange(0, s.camera.width / 2)));
  EXPECT_EQ(j3["status"], "found");

  // And `eval handle` agrees with the vs_truth block.
  const CliResult e = Cli("eval handle " + (scan / "gt" / "handle.json").string() + " " +
                          (out / "handle.json").string() + " --json");
  ASSERT_EQ(e.code, 0) << e.err;
  const nlohmann::json ej = nlohmann::json::parse(e.out);
  EXPECT_NEAR(ej["iou"].get<double>(), j["vs_truth"]["iou"].get<double>(), 1e-6);
  EXPECT_TRUE(ej["found"].get<bool>());
  const CliResult text = Cli("eval handle " + (scan / "gt" / "handle.json").string() + " " +
                             (out / "handle.json").string());
  EXPECT_THAT(text.out, HasSubstr("IoU"));
}

TEST_F(HandleCli, SuitePrintsTheTableAndTheSummary) {
  const CliResult r = Cli("eval handle-suite " + (root_ / "suite").string() + " --gt-depth --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["summary"]["found"], 2);
  EXPECT_EQ(j["scans"].size(), 2u);
  EXPECT_GT(j["summary"]["iou"]["median"].get<double>(), 0.7);
  const CliResult t = Cli("eval handle-suite " + (root_ / "suite").string() + " --gt-depth");
  ASSERT_EQ(t.code, 0) << t.err;
  EXPECT_THAT(t.out, HasSubstr("L F S M"));
  EXPECT_THAT(t.out, HasSubstr("found 2/2"));
}

TEST_F(HandleCli, BadInputGivesOneLineNamingIt) {
  const std::string scan = (root_ / "suite" / "lever").string();
  const std::string out = (root_ / "out_bad").string();
  CliResult r = Cli("handle " + scan + " --out " + out + " --depth /nonexistent/depth.png");
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("/nonexistent/depth.png"));
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  EXPECT_FALSE(fs::exists(fs::path(out) / "handle.json"));

  WriteDepthPng(root_ / "small.png", cv::Mat(10, 12, CV_32F, cv::Scalar(0.5)), 0.0001);
  r = Cli("handle " + scan + " --out " + out + " --depth " + (root_ / "small.png").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("12x10"));

  r = Cli("handle " + scan + " --out " + out + " --depth " + (root_ / "small.png").string() +
          " --gt-depth");
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("exclude"));

  r = Cli("handle " + scan + " --out " + out + " --confidence " + (root_ / "small.png").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("--confidence needs --depth"));
  WriteConfidencePng(root_ / "small_confidence.png", cv::Mat(10, 12, CV_32F, cv::Scalar(1.0)));
  const Scan lever = ReadScan(scan);
  WriteDepthPng(root_ / "lever_depth_bad.png", lever.ref().gt_depth_m, lever.depth_unit_m);
  r = Cli("handle " + scan + " --out " + out + " --depth " +
          (root_ / "lever_depth_bad.png").string() + " --confidence " +
          (root_ / "small_confidence.png").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("small_confidence.png: 12x10 confidence"));
  r = Cli("handle " + scan + " --out " + out + " --gt-depth --min-confidence 0.5");
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("--min-confidence needs a confidence"));
  EXPECT_FALSE(fs::exists(fs::path(out) / "handle.json"));

  std::ofstream(root_ / "broken.json") << "{\"found\": true, \"center_base_m\": [1, 2]}";
  r = Cli("eval handle " + scan + "/gt/handle.json " + (root_ / "broken.json").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("broken.json"));

  // One frame: nothing to reconstruct depth from, and the error names the scan.
  r = Cli("handle " + scan + " --out " + out);
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr(scan));

  r = Cli("eval handle-suite " + (root_ / "nothing_here").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("nothing_here"));
}

}  // namespace
}  // namespace armeye
