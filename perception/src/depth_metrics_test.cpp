#include "armeye/perception/depth_metrics.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace armeye {
namespace {

PinholeCamera SmallCamera() {
  PinholeCamera c;
  c.width = 80;
  c.height = 60;
  c.fx = c.fy = 100.0;
  c.cx = 39.5;
  c.cy = 29.5;
  return c;
}

TEST(EvaluateDepth, IsPerfectForTheGroundTruthItself) {
  const cv::Mat gt(60, 80, CV_32F, cv::Scalar(2.0f));
  const DepthMetrics m = EvaluateDepth(gt, gt, SmallCamera());
  EXPECT_EQ(m.gt_pixels, 4800);
  EXPECT_DOUBLE_EQ(m.completeness, 1.0);
  EXPECT_DOUBLE_EQ(m.abs_rel, 0.0);
  EXPECT_DOUBLE_EQ(m.rmse_m, 0.0);
  EXPECT_DOUBLE_EQ(m.delta_1_25, 1.0);
  EXPECT_FALSE(m.bad_disparity.has_value());
  ASSERT_FALSE(m.planes.empty());
  EXPECT_EQ(m.planes[0].pixels, 4800);
  EXPECT_NEAR(m.planes[0].std_m, 0.0, 1e-6);
}

TEST(EvaluateDepth, CountsMissingPixelsAsIncompleteAndBadInDisparity) {
  const cv::Mat gt(60, 80, CV_32F, cv::Scalar(1.0f));
  cv::Mat est = gt.clone();
  est(cv::Rect(0, 0, 40, 60)).setTo(std::nanf(""));  // half missing
  est(cv::Rect(40, 0, 20, 60)).setTo(1.1f);          // a quarter 10% too far
  DepthEvalOptions o;
  o.fx_baseline_px_m = 100.0;  // d = 100 / z: 1.1 m is 9.1 px off
  const DepthMetrics m = EvaluateDepth(est, gt, SmallCamera(), o);
  EXPECT_DOUBLE_EQ(m.completeness, 0.5);
  EXPECT_NEAR(m.abs_rel, 0.05, 1e-6);
  EXPECT_NEAR(m.rmse_m, std::sqrt(0.5 * 0.01), 1e-6);
  EXPECT_DOUBLE_EQ(m.delta_1_25, 1.0);
  ASSERT_TRUE(m.bad_disparity.has_value());
  EXPECT_DOUBLE_EQ(*m.bad_disparity, 0.75);
}

TEST(EvaluateDepth, MeasuresTheSpreadAboutAFittedPlane) {
  const cv::Mat gt(60, 80, CV_32F, cv::Scalar(1.0f));
  cv::Mat est = gt.clone();
  std::mt19937 rng(3);
  std::normal_distribution<float> n(0.0f, 0.002f);
  for (int i = 0; i < static_cast<int>(est.total()); ++i) est.at<float>(i) += n(rng);
  const DepthMetrics m = EvaluateDepth(est, gt, SmallCamera());
  ASSERT_FALSE(m.planes.empty());
  // Points move along rays that are near the optical axis, so the spread is about 2 mm.
  EXPECT_NEAR(m.planes[0].std_m, 0.002, 0.0002);
  EXPECT_NEAR(m.planes[0].mean_depth_m, 1.0, 1e-6);
}

TEST(EvaluateDepth, SeparatesTheSurfaceNoiseFromMisplacedOutlines) {
  // A plane at 1 m with a block at 0.9 m in its middle; the estimate is the truth plus 1 mm of
  // noise, with the block spread 2 px over the plane around it (foreground fattening).
  cv::Mat gt(60, 80, CV_32F, cv::Scalar(1.0f));
  gt(cv::Rect(30, 20, 20, 20)).setTo(0.9f);
  cv::Mat est = gt.clone();
  est(cv::Rect(28, 18, 24, 24)).setTo(0.9f);
  std::mt19937 rng(5);
  std::normal_distribution<float> n(0.0f, 0.001f);
  for (int i = 0; i < static_cast<int>(est.total()); ++i) est.at<float>(i) += n(rng);
  const DepthMetrics m = EvaluateDepth(est, gt, SmallCamera());
  ASSERT_FALSE(m.planes.empty());
  EXPECT_GT(m.planes[0].std_m, 0.01);  // the outline band dominates the whole region's spread
  EXPECT_NEAR(m.planes[0].interior_std_m, 0.001, 0.0002);
  EXPECT_LT(m.planes[0].interior_pixels, m.planes[0].estimated_pixels);
}

TEST(EvaluateDepth, RejectsMapsOfDifferentSizes) {
  EXPECT_THROW(EvaluateDepth(cv::Mat(10, 10, CV_32F), cv::Mat(10, 11, CV_32F), SmallCamera()),
               std::invalid_argument);
}

TEST(RectifiedFxBaseline, RecognisesARectifiedPairOnly) {
  Scan s;
  s.camera = SmallCamera();
  s.frames.resize(2);
  s.frames[1].T_base_camera.translation() = Eigen::Vector3d(0.16, 0, 0);
  ASSERT_TRUE(RectifiedFxBaseline(s).has_value());
  EXPECT_DOUBLE_EQ(*RectifiedFxBaseline(s), 16.0);
  s.frames[1].T_base_camera.translation() = Eigen::Vector3d(0.16, 0.01, 0);
  EXPECT_FALSE(RectifiedFxBaseline(s).has_value());
  s.frames.resize(3);
  EXPECT_FALSE(RectifiedFxBaseline(s).has_value());
}

}  // namespace
}  // namespace armeye
