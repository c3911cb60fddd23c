#include "armeye/io/scan_io.hpp"

#include <filesystem>
#include <fstream>
#include <regex>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "armeye/io/image_io.hpp"

namespace fs = std::filesystem;
using ::testing::HasSubstr;

namespace armeye {
namespace {

class ScanIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("armeye_scan_io_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    WriteScan(MakeScan(), dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  static Scan MakeScan() {
    Scan s;
    s.name = "unit";
    s.source = "scan_io_test";
    s.depth_unit_m = 0.0001;
    s.camera.width = 64;
    s.camera.height = 48;
    s.camera.fx = s.camera.fy = 100.0;
    s.camera.cx = 31.5;
    s.camera.cy = 23.5;
    s.reference = 1;
    for (int i = 0; i < 3; ++i) {
      ScanFrame f;
      f.image = cv::Mat(48, 64, CV_8UC1, cv::Scalar(40 * i));
      f.T_base_camera.translation() = Eigen::Vector3d(0.01 * i, 0, 0);
      f.gt_depth_m = cv::Mat(48, 64, CV_32F, cv::Scalar(0.5 + 0.1 * i));
      f.joints_rad = std::vector<double>{0.1, 0.2, 0.3 * i};
      f.stamp_ns = 1000 * i;
      s.frames.push_back(f);
    }
    s.gt.labels = cv::Mat(48, 64, CV_16U, cv::Scalar(0));
    s.gt.labels(cv::Rect(10, 10, 5, 5)).setTo(3);
    HandleTruth h;
    h.found = true;
    h.box.center_m = {0.1, 0.2, 0.3};
    h.box.size_m = {0.1, 0.03, 0.05};
    s.gt.handle = h;
    return s;
  }

  std::string Yaml() {
    std::ifstream in(dir_ / "scan.yaml");
    return {std::istreambuf_iterator<char>(in), {}};
  }
  void SetYaml(const std::string& text) { std::ofstream(dir_ / "scan.yaml") << text; }
  void Replace(const std::string& pattern, const std::string& with) {
    const std::string y = Yaml();
    const std::string out =
        std::regex_replace(y, std::regex(pattern), with, std::regex_constants::format_first_only);
    ASSERT_NE(out, y) << "pattern not found: " << pattern;
    SetYaml(out);
  }
  std::string ReadError() {
    try {
      ReadScan(dir_);
    } catch (const ScanError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.find('\n'), std::string::npos) << "error must be one line: " << what;
      return what;
    }
    ADD_FAILURE() << "ReadScan accepted a broken scan";
    return {};
  }

  fs::path dir_;
};

TEST_F(ScanIoTest, WrittenScanReadsBackWithEveryField) {
  const Scan s = ReadScan(dir_);
  ASSERT_EQ(s.frames.size(), 3u);
  EXPECT_EQ(s.reference, 1);
  EXPECT_EQ(s.name, "unit");
  EXPECT_DOUBLE_EQ(s.depth_unit_m, 0.0001);
  EXPECT_EQ(s.frames[2].image.at<uint8_t>(5, 5), 80);
  EXPECT_NEAR(s.frames[2].T_base_camera.translation().x(), 0.02, 1e-12);
  EXPECT_NEAR(s.frames[2].gt_depth_m.at<float>(3, 3), 0.7f, 1e-4);
  ASSERT_TRUE(s.frames[2].joints_rad.has_value());
  EXPECT_NEAR((*s.frames[2].joints_rad)[2], 0.6, 1e-12);
  EXPECT_EQ(*s.frames[1].stamp_ns, 1000);
  EXPECT_EQ(s.gt.labels.at<uint16_t>(12, 12), 3);
  ASSERT_TRUE(s.gt.handle.has_value());
  EXPECT_NEAR(s.gt.handle->box.size_m.y(), 0.03, 1e-12);
  const auto [lo, hi] = s.BaselineRangeM();
  EXPECT_NEAR(lo, 0.01, 1e-12);
  EXPECT_NEAR(hi, 0.01, 1e-12);
}

TEST_F(ScanIoTest, RejectsAnUnknownFormatTag) {
  Replace("format: armeye-scan/1", "format: armeye-scan/9");
  EXPECT_THAT(ReadError(), HasSubstr("format: unknown format tag 'armeye-scan/9'"));
}

TEST_F(ScanIoTest, RejectsAMissingImageNamingTheFrame) {
  fs::remove(dir_ / "images/0002.png");
  EXPECT_THAT(ReadError(), HasSubstr("frames[2].image: cannot read image 'images/0002.png'"));
}

TEST_F(ScanIoTest, RejectsACorruptImage) {
  std::ofstream(dir_ / "images/0001.png") << "not a png";
  EXPECT_THAT(ReadError(), HasSubstr("frames[1].image: cannot read image"));
}

TEST_F(ScanIoTest, RejectsAnImageOfTheWrongSize) {
  cv::imwrite((dir_ / "images/0000.png").string(), cv::Mat(40, 64, CV_8UC1, cv::Scalar(1)));
  EXPECT_THAT(ReadError(),
              HasSubstr("frames[0].image: image 'images/0000.png' is 64x40 but camera is 64x48"));
}

TEST_F(ScanIoTest, RejectsATransformWithoutSixteenNumbers) {
  Replace("T_base_camera: \\[1, ", "T_base_camera: [");
  EXPECT_THAT(ReadError(), HasSubstr("frames[0].T_base_camera: expected 16 numbers"));
}

TEST_F(ScanIoTest, RejectsANonRigidTransform) {
  Replace("T_base_camera: \\[1, ", "T_base_camera: [1.1, ");
  EXPECT_THAT(ReadError(), HasSubstr("frames[0].T_base_camera: rotation is not orthonormal"));
}

TEST_F(ScanIoTest, RejectsALastRowOtherThan0001) {
  Replace("0, 0, 0, 1\\]", "0, 0, 1, 1]");
  EXPECT_THAT(ReadError(), HasSubstr("frames[0].T_base_camera: last row must be 0 0 0 1"));
}

TEST_F(ScanIoTest, RejectsAReferenceOutOfRange) {
  Replace("reference: 1", "reference: 3");
  EXPECT_THAT(ReadError(), HasSubstr("reference: 3 is out of range for 3 frames"));
}

TEST_F(ScanIoTest, RejectsANonPositiveFocalLength) {
  Replace("fx: 100", "fx: -100");
  EXPECT_THAT(ReadError(), HasSubstr("camera.fx: focal length must be positive"));
}

TEST_F(ScanIoTest, RejectsGroundTruthDepthOfTheWrongSize) {
  WriteDepthPng(dir_ / "gt/depth_0001.png", cv::Mat(10, 10, CV_32F, cv::Scalar(1.0)), 0.0001);
  EXPECT_THAT(
      ReadError(),
      HasSubstr("frames[1].gt_depth: depth 'gt/depth_0001.png' is 10x10 but camera is 64x48"));
}

TEST_F(ScanIoTest, RejectsMalformedYamlWithItsLine) {
  SetYaml("format: armeye-scan/1\ncamera: [\n");
  EXPECT_THAT(ReadError(), HasSubstr("invalid YAML"));
}

TEST_F(ScanIoTest, RejectsANumberThatIsText) {
  Replace("cx: 31.5", "cx: left");
  EXPECT_THAT(ReadError(), HasSubstr("camera.cx: expected a number, got 'left'"));
}

TEST_F(ScanIoTest, RejectsAMissingFolder) {
  EXPECT_THROW(ReadScan(dir_ / "nope"), ScanError);
}

TEST_F(ScanIoTest, FolderWriterKeepsAReadableScanAfterEveryFrame) {
  const fs::path out = dir_ / "partial";
  Scan header = MakeScan();
  header.reference = 2;
  ScanFolderWriter w(out, header);
  w.AppendFrame(header.frames[0]);
  {
    const Scan s = ReadScan(out);
    EXPECT_EQ(s.frames.size(), 1u);
    EXPECT_EQ(s.reference, 0);
  }
  w.AppendFrame(header.frames[1]);
  w.MarkIncomplete("drive 2 fault");
  const Scan s = ReadScan(out);
  EXPECT_EQ(s.frames.size(), 2u);
  std::ifstream in(out / "scan.yaml");
  const std::string yaml{std::istreambuf_iterator<char>(in), {}};
  EXPECT_THAT(yaml, HasSubstr("incomplete: \"drive 2 fault\""));
}

std::vector<fs::path> SharedScans() {
  std::vector<fs::path> out;
  const fs::path root = ARMEYE_SHARED_DATA_DIR;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.path().filename() == "scan.yaml") out.push_back(e.path().parent_path());
  return out;
}

TEST(SharedData, EveryScanUnderSharedDataReads) {
  const auto scans = SharedScans();
  ASSERT_GE(scans.size(), 8u) << "shared data not found at " << ARMEYE_SHARED_DATA_DIR;
  for (const fs::path& p : scans) {
    SCOPED_TRACE(p.string());
    const Scan s = ReadScan(p);
    std::string why;
    EXPECT_TRUE(s.IsValid(&why)) << why;
    EXPECT_GE(s.frames.size(), 2u);
    EXPECT_FALSE(s.ref().gt_depth_m.empty());
  }
}

}  // namespace
}  // namespace armeye
