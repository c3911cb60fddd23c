// armeye info against every shared scan and every broken case the reader must name.
#include <filesystem>
#include <fstream>
#include <regex>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"

namespace fs = std::filesystem;
using armeye::testing::Quote;
using armeye::testing::RunCli;
using ::testing::HasSubstr;

namespace {

std::vector<fs::path> SharedScans() {
  std::vector<fs::path> out;
  for (const auto& e : fs::recursive_directory_iterator(ARMEYE_SHARED_DATA_DIR))
    if (e.path().filename() == "scan.yaml") out.push_back(e.path().parent_path());
  std::sort(out.begin(), out.end());
  return out;
}

TEST(ArmeyeInfo, DescribesEverySharedScanAsJson) {
  const auto scans = SharedScans();
  ASSERT_GE(scans.size(), 8u);
  for (const fs::path& scan : scans) {
    SCOPED_TRACE(scan.string());
    const auto r = RunCli("info --json " + Quote(scan));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_GE(j.at("frames").get<int>(), 2);
    EXPECT_GT(j.at("baseline_mm").at("max").get<double>(), 0.0);
    EXPECT_TRUE(j.at("ground_truth").at("reference_depth").get<bool>());
  }
}

TEST(ArmeyeInfo, PrintsTheMiddleburyBaselineInMillimetres) {
  const auto r = RunCli("info " + Quote(fs::path(ARMEYE_SHARED_DATA_DIR) / "middlebury2003-cones"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("160.00 - 160.00 mm"));
  EXPECT_THAT(r.out, HasSubstr("450x375"));
}

// Copies a shared scan's scan.yaml into a temp folder whose images point back at the original.
class BrokenScan : public ::testing::Test {
 protected:
  void SetUp() override {
    src_ = fs::path(ARMEYE_SHARED_DATA_DIR) / "middlebury2003-cones";
    dir_ = fs::temp_directory_path() /
           ("armeye_info_broken_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    std::ifstream in(src_ / "scan.yaml");
    yaml_.assign(std::istreambuf_iterator<char>(in), {});
    for (const char* rel : {"im2.png", "im6.png", "gt/depth_im2.png"})
      yaml_ = std::regex_replace(yaml_, std::regex(std::string(" ") + rel),
                                 " " + (src_ / rel).string());
  }
  void TearDown() override { fs::remove_all(dir_); }
  void Edit(const std::string& pattern, const std::string& with) {
    const std::string before = yaml_;
    yaml_ = std::regex_replace(yaml_, std::regex(pattern), with,
                               std::regex_constants::format_first_only);
    ASSERT_NE(before, yaml_) << pattern;
  }
  std::string Error() {
    std::ofstream(dir_ / "scan.yaml") << yaml_;
    const auto r = RunCli("info " + Quote(dir_));
    EXPECT_NE(r.exit_code, 0);
    EXPECT_TRUE(r.out.empty()) << r.out;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    return r.err;
  }
  fs::path src_, dir_;
  std::string yaml_;
};

TEST_F(BrokenScan, CopyReadsLikeTheOriginal) {
  std::ofstream(dir_ / "scan.yaml") << yaml_;
  EXPECT_EQ(RunCli("info " + Quote(dir_)).exit_code, 0);
}
TEST_F(BrokenScan, MissingImageIsNamed) {
  Edit("im6\\.png", "im7.png");
  EXPECT_THAT(Error(), HasSubstr("frames[1].image: cannot read image"));
}
TEST_F(BrokenScan, ImageOfTheWrongSizeIsNamed) {
  Edit("width: 450", "width: 451");
  EXPECT_THAT(Error(), HasSubstr("frames[0].image: image '"));
}
TEST_F(BrokenScan, TransformWithFifteenNumbersIsNamed) {
  Edit("\\[1, 0, 0, 0.16, ", "[1, 0, 0.16, ");
  EXPECT_THAT(Error(), HasSubstr("frames[1].T_base_camera: expected 16 numbers"));
}
TEST_F(BrokenScan, NonRigidTransformIsNamed) {
  Edit("\\[1, 0, 0, 0.16, ", "[2, 0, 0, 0.16, ");
  EXPECT_THAT(Error(), HasSubstr("frames[1].T_base_camera: rotation is not orthonormal"));
}
TEST_F(BrokenScan, BadLastRowIsNamed) {
  Edit("0, 0, 0, 1\\]", "0, 0, 0, 2]");
  EXPECT_THAT(Error(), HasSubstr("T_base_camera: last row must be 0 0 0 1"));
}
TEST_F(BrokenScan, ReferenceOutOfRangeIsNamed) {
  Edit("reference: 0", "reference: 2");
  EXPECT_THAT(Error(), HasSubstr("reference: 2 is out of range for 2 frames"));
}
TEST_F(BrokenScan, UnknownFormatTagIsNamed) {
  Edit("armeye-scan/1", "armeye-scan/2");
  EXPECT_THAT(Error(), HasSubstr("format: unknown format tag"));
}
TEST_F(BrokenScan, NonPositiveFocalLengthIsNamed) {
  Edit("fy: 400", "fy: 0");
  EXPECT_THAT(Error(), HasSubstr("camera.fy: focal length must be positive"));
}
TEST_F(BrokenScan, GroundTruthDepthOfTheWrongSizeIsNamed) {
  Edit(std::regex_replace((src_ / "gt/depth_im2.png").string(), std::regex("[.]"), "\\."),
       (fs::path(ARMEYE_SHARED_DATA_DIR) / "middlebury2006-aloe/gt/depth_left.png").string());
  EXPECT_THAT(Error(), HasSubstr("frames[0].gt_depth: depth '"));
}

TEST(ArmeyeCli, EveryCommandHasHelp) {
  const auto top = RunCli("--help");
  ASSERT_EQ(top.exit_code, 0);
  EXPECT_THAT(top.out, HasSubstr("info"));
  const auto info = RunCli("info --help");
  EXPECT_EQ(info.exit_code, 0);
  EXPECT_THAT(info.out, HasSubstr("--json"));
}

TEST(ArmeyeCli, UnknownCommandFailsWithUsage) {
  const auto r = RunCli("frobnicate");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_FALSE(r.err.empty());
}

}  // namespace
