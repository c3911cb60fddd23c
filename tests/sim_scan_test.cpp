// End to end: `armeye sim render` writes scans that the scan reader accepts, with ground truth
// that is consistent with the images (reprojection with true depth and poses makes views agree).
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "armeye/io/scan_io.hpp"

namespace armeye {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

struct CliResult {
  int exit_code = -1;
  std::string out, err;
};

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

fs::path TempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("armeye_sim_test_" + name + "_" +
                      std::to_string(::testing::UnitTest::GetInstance()->random_seed()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

CliResult RunCli(const std::string& args, const fs::path& dir) {
  const fs::path out = dir / "stdout.txt", err = dir / "stderr.txt";
  const std::string cmd =
      std::string(ARMEYE_CLI) + " " + args + " >" + out.string() + " 2>" + err.string();
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = Slurp(out);
  r.err = Slurp(err);
  return r;
}

fs::path SceneFile(const std::string& rel) {
  return fs::path(ARMEYE_SOURCE_DIR) / "configs" / "scenes" / rel;
}

// Renders two committed scenes once for the whole suite.
class SimScans : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(TempDir("scans"));
    door_ = new CliResult(RunCli("sim render " + SceneFile("door/paint-lever.yaml").string() +
                                     " --out " + (*dir_ / "door").string() + " --json",
                                 *dir_));
    table_ = new CliResult(RunCli("sim render " + SceneFile("tabletop/clutter-1.yaml").string() +
                                      " --out " + (*dir_ / "table").string() + " --json",
                                  *dir_));
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete door_;
    delete table_;
  }
  static fs::path* dir_;
  static CliResult* door_;
  static CliResult* table_;
};
fs::path* SimScans::dir_ = nullptr;
CliResult* SimScans::door_ = nullptr;
CliResult* SimScans::table_ = nullptr;

TEST_F(SimScans, RenderWritesAScanWithDepthLabelsAndHandleBox) {
  ASSERT_EQ(door_->exit_code, 0) << door_->err;
  const nlohmann::json j = nlohmann::json::parse(door_->out);
  EXPECT_EQ(j["frames"], 17);
  EXPECT_EQ(j["scene"], "paint-lever");
  ASSERT_TRUE(j.contains("handle"));
  const Scan scan = ReadScan(*dir_ / "door");
  ASSERT_EQ(scan.frames.size(), 17u);
  EXPECT_EQ(scan.reference, 8);
  EXPECT_DOUBLE_EQ(scan.depth_unit_m, 0.0001);
  EXPECT_EQ(scan.camera.width, 656);
  EXPECT_EQ(scan.camera.height, 491);
  EXPECT_DOUBLE_EQ(scan.camera.fx, 1616.0);
  for (const ScanFrame& f : scan.frames) {
    EXPECT_FALSE(f.gt_depth_m.empty());
    EXPECT_EQ(f.image.type(), CV_8UC1);
  }
  ASSERT_FALSE(scan.gt.labels.empty());
  ASSERT_TRUE(scan.gt.handle.has_value());
  const HandleTruth& h = *scan.gt.handle;
  EXPECT_TRUE(h.found);
  // The lever (configs/scenes/make_suites.py): rose r 2.6 cm, bar and tip reaching y = 11.9 cm,
  // 5.9 cm deep. Long axis horizontal, normal toward the camera (-x).
  EXPECT_NEAR(std::abs(h.box.axes(0, 1)), 1.0, 1e-9);
  EXPECT_NEAR(h.box.axes(2, 0), -1.0, 1e-9);
  EXPECT_NEAR(h.box.size_m.x(), 0.145, 1e-6);
  EXPECT_NEAR(h.box.size_m.y(), 0.052, 1e-6);
  EXPECT_NEAR(h.box.size_m.z(), 0.059, 1e-6);
  // The labelled pixels back-project into the handle box.
  const ScanFrame& ref = scan.ref();
  int inside = 0, labelled = 0;
  for (int v = 0; v < scan.camera.height; ++v)
    for (int u = 0; u < scan.camera.width; ++u) {
      if (scan.gt.labels.at<std::uint16_t>(v, u) == 0) continue;
      ++labelled;
      const Eigen::Vector3d p =
          ref.T_base_camera *
          scan.camera.Unproject({double(u), double(v)}, ref.gt_depth_m.at<float>(v, u));
      inside += h.box.Contains(p, 2e-4);
    }
  EXPECT_GT(labelled, 2000);
  EXPECT_EQ(inside, labelled);
}

TEST_F(SimScans, TabletopScanHasTheAppearanceImageAndSeveralObjects) {
  ASSERT_EQ(table_->exit_code, 0) << table_->err;
  const Scan scan = ReadScan(*dir_ / "table");
  ASSERT_FALSE(scan.appearance.empty());
  EXPECT_FALSE(scan.gt.handle.has_value());
  EXPECT_GT(cv::norm(scan.appearance, scan.ref().image, cv::NORM_L1), 0.0);
  double max_label = 0.0;
  cv::minMaxLoc(scan.gt.labels, nullptr, &max_label);
  EXPECT_GE(max_label, 4.0);
  EXPECT_GE(nlohmann::json::parse(table_->out)["objects_in_reference_view"].get<int>(), 4);
}

// Mean absolute difference between the reference image and frame `other` resampled at the
// reprojection of every reference pixel through its true depth; pixels occluded in the other
// view or next to depth edges are skipped. `shift_m` perturbs the other frame's pose.
double ReprojectionError(const Scan& scan, int other, double shift_m, int* used) {
  const ScanFrame& ref = scan.ref();
  const ScanFrame& f = scan.frames.at(static_cast<std::size_t>(other));
  Eigen::Isometry3d T_other = f.T_base_camera;
  T_other.translation() +=
      shift_m * (f.T_base_camera.translation() - ref.T_base_camera.translation()).normalized();
  const Eigen::Isometry3d T_other_ref = T_other.inverse() * ref.T_base_camera;
  cv::Mat other_f;
  f.image.convertTo(other_f, CV_32F);
  double sum = 0.0;
  *used = 0;
  const PinholeCamera& cam = scan.camera;
  for (int v = 2; v < cam.height - 2; ++v)
    for (int u = 2; u < cam.width - 2; ++u) {
      const float z = ref.gt_depth_m.at<float>(v, u);
      if (!IsValidDepth(z)) continue;
      bool edge = false;
      for (int dv = -2; dv <= 2 && !edge; ++dv)
        for (int du = -2; du <= 2 && !edge; ++du) {
          const float zn = ref.gt_depth_m.at<float>(v + dv, u + du);
          edge = !IsValidDepth(zn) || std::abs(zn - z) > 0.004f;
        }
      if (edge) continue;
      const Eigen::Vector3d q = T_other_ref * cam.Unproject({double(u), double(v)}, z);
      Eigen::Vector2d uv;
      if (!cam.Project(q, &uv) || uv.x() < 1 || uv.y() < 1 || uv.x() > cam.width - 2 ||
          uv.y() > cam.height - 2)
        continue;
      const float z_other = f.gt_depth_m.at<float>(static_cast<int>(std::lround(uv.y())),
                                                   static_cast<int>(std::lround(uv.x())));
      if (!IsValidDepth(z_other) || std::abs(z_other - q.z()) > 0.003) continue;  // occluded
      cv::Mat patch;
      cv::getRectSubPix(other_f, cv::Size(1, 1), cv::Point2f(float(uv.x()), float(uv.y())), patch);
      sum += std::abs(patch.at<float>(0, 0) - ref.image.at<std::uint8_t>(v, u));
      ++*used;
    }
  return *used ? sum / *used : 1e9;
}

TEST_F(SimScans, ReprojectingWithTrueDepthAndPosesMakesTheImagesAgree) {
  ASSERT_EQ(table_->exit_code, 0) << table_->err;
  const Scan scan = ReadScan(*dir_ / "table");
  for (int other : {0, 16}) {  // 8 cm either side of the reference
    int used = 0, used_wrong = 0;
    const double err = ReprojectionError(scan, other, 0.0, &used);
    const double wrong = ReprojectionError(scan, other, 0.004, &used_wrong);
    RecordProperty("reprojection_mad_frame_" + std::to_string(other), std::to_string(err));
    RecordProperty("reprojection_mad_shifted_frame_" + std::to_string(other),
                   std::to_string(wrong));
    EXPECT_GT(used, scan.camera.width * scan.camera.height / 2) << other;
    // Sensor noise (sigma 1.2 per image), interpolation and moving highlights only.
    EXPECT_LT(err, 3.5) << other;
    // A 4 mm pose error must be visible: the check is sensitive.
    EXPECT_GT(wrong, 1.5 * err) << other << ": " << wrong << " vs " << err;
  }
}

TEST(SimCli, RenderSuiteWritesOneScanPerSceneFile) {
  const fs::path dir = TempDir("suite");
  fs::create_directories(dir / "scenes");
  for (const char* name : {"one", "two"}) {
    std::ofstream(dir / "scenes" / (std::string(name) + ".yaml"))
        << "camera: {width: 64, height: 48, fx: 80, fy: 80}\n"
           "materials: {m: {color: 0.6}}\n"
           "objects:\n"
           "  - {role: support, shape: plane, position_m: [1, 0, 0], axis: [-1, 0, 0], material: "
           "m}\n"
           "  - {shape: sphere, radius_m: 0.1, position_m: [0.9, 0, 0], material: m}\n"
           "trajectory: {position_m: [0, 0, 0], look_at_m: [1, 0, 0], count: 3}\n";
  }
  const CliResult r = RunCli("sim render-suite " + (dir / "scenes").string() + " --out " +
                                 (dir / "out").string() + " --json",
                             dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["count"], 2);
  for (const char* name : {"one", "two"}) {
    const Scan s = ReadScan(dir / "out" / name);
    EXPECT_EQ(s.frames.size(), 3u);
    EXPECT_EQ(s.reference, 1);
  }
  // A second run refuses to overwrite without --force, and keeps what is there.
  const CliResult again = RunCli(
      "sim render-suite " + (dir / "scenes").string() + " --out " + (dir / "out").string(), dir);
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_THAT(again.err, HasSubstr("already exists"));
  EXPECT_NO_THROW(ReadScan(dir / "out" / "one"));
  fs::remove_all(dir);
}

TEST(SimCli, ABadSceneGivesOneLineNamingFileAndKeyAndLeavesOutputAlone) {
  const fs::path dir = TempDir("bad");
  const fs::path scene = dir / "bad.yaml";
  std::ofstream(scene) << "materials: {m: {color: 0.6}}\n"
                          "objects: [{shape: sphere, radius_m: -1, material: m}]\n"
                          "trajectory: {position_m: [0, 0, 0], look_at_m: [1, 0, 0]}\n";
  fs::create_directories(dir / "out");
  std::ofstream(dir / "out" / "keep.txt") << "precious";
  const CliResult r =
      RunCli("sim render " + scene.string() + " --out " + (dir / "out").string() + " --force", dir);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr(scene.string() + ": objects[0]"));
  EXPECT_THAT(r.err, HasSubstr("radius_m must be positive"));
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  EXPECT_EQ(Slurp(dir / "out" / "keep.txt"), "precious");
  const CliResult missing =
      RunCli("sim render " + (dir / "nope.yaml").string() + " --out " + (dir / "o2").string(), dir);
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_THAT(missing.err, HasSubstr("nope.yaml: cannot open scene file"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace armeye
