// ReconstructDepth's contract: options validation and rejection of degenerate scans.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "armeye/perception/depth.hpp"
#include "depth_testing.hpp"

namespace armeye {
namespace {

using ::testing::HasSubstr;

Scan TinyScan(int frames, double spacing_m) {
  const PinholeCamera cam = depth_testing::ThesisCamera(0.25);
  return depth_testing::RenderScan(
      {depth_testing::FrontoParallel(0.5)}, cam,
      depth_testing::LinePoses(frames, spacing_m, Eigen::Isometry3d::Identity()), frames / 2);
}

std::string MessageOf(const Scan& scan, const DepthOptions& options = {}) {
  try {
    ReconstructDepth(scan, options);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no exception)";
}

TEST(DepthOptions, DefaultsAreValid) {
  std::string why;
  EXPECT_TRUE(DepthOptions{}.IsValid(&why)) << why;
}

TEST(DepthOptions, RejectsAnInvertedDepthRangeWithASentence) {
  DepthOptions o;
  o.min_depth_m = 2.0;
  o.max_depth_m = 1.0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("min_depth_m"));
  o = DepthOptions{};
  o.best_view_fraction = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("best_view_fraction"));
  EXPECT_THAT(MessageOf(TinyScan(3, 0.01), o), HasSubstr("best_view_fraction"));
}

TEST(DepthMethodNames, RoundTrip) {
  DepthMethod m = DepthMethod::kFast;
  ASSERT_TRUE(ParseDepthMethod("thesis", &m));
  EXPECT_EQ(m, DepthMethod::kThesis);
  EXPECT_EQ(ToString(m), "thesis");
  EXPECT_FALSE(ParseDepthMethod("magic", &m));
}

TEST(ReconstructDepth, RejectsASingleFrame) {
  EXPECT_THAT(MessageOf(TinyScan(1, 0.01)), HasSubstr("at least two"));
}

TEST(ReconstructDepth, RejectsIdenticalPoses) {
  EXPECT_THAT(MessageOf(TinyScan(3, 0.0)), HasSubstr("no parallax"));
  DepthOptions thesis;
  thesis.method = DepthMethod::kThesis;
  EXPECT_THAT(MessageOf(TinyScan(3, 0.0), thesis), HasSubstr("no parallax"));
}

TEST(ReconstructDepth, RejectsImagesOfTheWrongSize) {
  Scan s = TinyScan(3, 0.01);
  cv::resize(s.frames[1].image, s.frames[1].image, cv::Size(50, 40));
  EXPECT_THAT(MessageOf(s), HasSubstr("frames[1].image"));
}

TEST(ReconstructDepth, RejectsAReferenceOutOfRange) {
  Scan s = TinyScan(3, 0.01);
  s.reference = 5;
  EXPECT_THAT(MessageOf(s), HasSubstr("reference"));
}

TEST(ReconstructDepth, FillsEveryOutputOfTheContract) {
  const Scan s = TinyScan(5, 0.01);
  const DepthResult r = ReconstructDepth(s);
  ASSERT_EQ(r.depth_m.size(), s.camera.size());
  EXPECT_EQ(r.depth_m.type(), CV_32F);
  EXPECT_EQ(r.confidence.type(), CV_32F);
  EXPECT_EQ(r.points_base.type(), CV_32FC3);
  EXPECT_GT(r.valid_fraction, 0.5);
  EXPECT_FALSE(r.timings.empty());
  EXPECT_GT(r.total_seconds, 0.0);
  EXPECT_LT(r.min_depth_m, 0.5);
  EXPECT_GT(r.max_depth_m, 0.5);
  for (int y = 0; y < r.depth_m.rows; ++y)
    for (int x = 0; x < r.depth_m.cols; ++x) {
      const float z = r.depth_m.at<float>(y, x), c = r.confidence.at<float>(y, x);
      ASSERT_TRUE(std::isnan(z) || z > 0.0f);
      ASSERT_GE(c, 0.0f);
      ASSERT_LE(c, 1.0f);
      // The reference camera is the base frame here, so points_base z is the depth.
      if (std::isnan(z)) {
        ASSERT_EQ(c, 0.0f);
      } else {
        ASSERT_NEAR(r.points_base.at<cv::Vec3f>(y, x)[2], z, 1e-5);
      }
    }
}

}  // namespace
}  // namespace armeye
