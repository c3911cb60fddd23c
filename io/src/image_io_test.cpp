#include "armeye/io/image_io.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "armeye/io/ply.hpp"

namespace fs = std::filesystem;

namespace armeye {
namespace {

fs::path Tmp(const std::string& name) {
  return fs::temp_directory_path() / ("armeye_io_" + std::to_string(::getpid()) + "_" + name);
}

TEST(DepthPng, RoundTripsInTheScanUnitWithUnknownAsZero) {
  cv::Mat d(4, 5, CV_32F, cv::Scalar(0.51234f));
  d.at<float>(1, 1) = std::numeric_limits<float>::quiet_NaN();
  d.at<float>(2, 2) = 100.0f;  // beyond 65535 units of 0.1 mm: unknown
  const fs::path p = Tmp("depth.png");
  WriteDepthPng(p, d, 0.0001);
  const cv::Mat back = ReadDepthPng(p, 0.0001);
  EXPECT_NEAR(back.at<float>(0, 0), 0.5123f, 1e-6);
  EXPECT_TRUE(std::isnan(back.at<float>(1, 1)));
  EXPECT_TRUE(std::isnan(back.at<float>(2, 2)));
  fs::remove(p);
}

TEST(DepthPng, RefusesAnEightBitImage) {
  const fs::path p = Tmp("gray.png");
  WriteImage(p, cv::Mat(3, 3, CV_8U, cv::Scalar(7)));
  EXPECT_THROW(ReadDepthPng(p, 0.001), std::runtime_error);
  fs::remove(p);
}

TEST(ConfidencePng, RoundTripsToTheNearestOf256LevelsAndRefusesSixteenBits) {
  cv::Mat c(3, 4, CV_32F, cv::Scalar(0.3f));
  c.at<float>(0, 0) = 1.0f;
  c.at<float>(1, 1) = 0.0f;
  const fs::path p = Tmp("confidence.png");
  WriteConfidencePng(p, c);
  const cv::Mat back = ReadConfidencePng(p);
  ASSERT_EQ(back.type(), CV_32F);
  EXPECT_FLOAT_EQ(back.at<float>(0, 0), 1.0f);
  EXPECT_FLOAT_EQ(back.at<float>(1, 1), 0.0f);
  EXPECT_NEAR(back.at<float>(2, 3), 0.3f, 0.5 / 255);
  WriteImage(p, cv::Mat(3, 3, CV_16U, cv::Scalar(7)));
  try {
    ReadConfidencePng(p);
    ADD_FAILURE() << "a 16-bit confidence was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("single-channel 8-bit"), std::string::npos) << e.what();
  }
  fs::remove(p);
}

// cv::imread offers unknown files to every decoder; GDCM aborts on "DICM" at offset 128.
TEST(ReadImage8, RefusesAFileOfNoFormatItReadsWithOneLineInsteadOfDecodingIt) {
  const fs::path p = Tmp("dicom.png");
  std::string bytes(200, '\xff');
  bytes.replace(128, 4, "DICM");
  std::ofstream(p, std::ios::binary) << bytes;
  for (const auto& read : {+[](const fs::path& f) { ReadImage8(f); },
                           +[](const fs::path& f) { ReadDepthPng(f, 0.001); },
                           +[](const fs::path& f) { ReadLabelsPng(f); }}) {
    try {
      read(p);
      ADD_FAILURE() << "accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("dicom.png: not a PNG, JPEG"), std::string::npos)
          << e.what();
    }
  }
  fs::remove(p);
}

TEST(ColorizeDepth, PaintsUnknownPixelsBlack) {
  cv::Mat d(8, 8, CV_32F, cv::Scalar(1.0f));
  d(cv::Rect(0, 0, 4, 8)).setTo(2.0f);
  d.at<float>(7, 7) = std::numeric_limits<float>::quiet_NaN();
  const cv::Mat c = ColorizeDepth(d);
  EXPECT_EQ(c.type(), CV_8UC3);
  EXPECT_EQ(c.at<cv::Vec3b>(7, 7), cv::Vec3b(0, 0, 0));
  EXPECT_NE(c.at<cv::Vec3b>(0, 0), c.at<cv::Vec3b>(0, 6));
}

TEST(Ply, RoundTripsEveryAttribute) {
  PointCloud c;
  for (int i = 0; i < 10; ++i) {
    c.xyz_m.emplace_back(0.1f * i, -0.2f, 1.5f);
    c.rgb.push_back({static_cast<uint8_t>(i), 2, 3});
    c.normal.emplace_back(0.f, 0.f, 1.f);
    c.label.push_back(static_cast<uint32_t>(i % 3));
  }
  const fs::path p = Tmp("cloud.ply");
  WritePly(p, c);
  const PointCloud b = ReadPly(p);
  ASSERT_EQ(b.size(), 10u);
  EXPECT_FLOAT_EQ(b.xyz_m[7].x(), 0.7f);
  EXPECT_EQ(b.rgb[7][0], 7);
  EXPECT_FLOAT_EQ(b.normal[3].z(), 1.0f);
  EXPECT_EQ(b.label[5], 2u);
  fs::remove(p);
}

TEST(Ply, RejectsATruncatedFile) {
  PointCloud c;
  c.xyz_m.assign(100, Eigen::Vector3f::Ones());
  const fs::path p = Tmp("trunc.ply");
  WritePly(p, c);
  fs::resize_file(p, fs::file_size(p) - 10);
  EXPECT_THROW(ReadPly(p), std::runtime_error);
  fs::remove(p);
}

}  // namespace
}  // namespace armeye
