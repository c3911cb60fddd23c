#include "armeye/perception/features.hpp"

#include <random>

#include <gtest/gtest.h>

namespace armeye {
namespace {

PinholeCamera Camera(int w, int h) {
  PinholeCamera c;
  c.width = w;
  c.height = h;
  c.fx = c.fy = 500;
  c.cx = w / 2.0;
  c.cy = h / 2.0;
  return c;
}

TEST(KittlerIllingworth, PutsTheThresholdBetweenTwoPopulations) {
  std::mt19937 rng(3);
  std::normal_distribution<float> a(1.0f, 0.2f), b(5.0f, 0.5f);
  cv::Mat v(100, 100, CV_32F);
  for (int i = 0; i < 10000; ++i) v.at<float>(i) = i < 8000 ? a(rng) : b(rng);
  const double t = KittlerIllingworthThreshold(v);
  EXPECT_GT(t, 1.6);
  EXPECT_LT(t, 4.0);
}

TEST(KittlerIllingworth, HonoursTheMask) {
  cv::Mat v(10, 10, CV_32F, cv::Scalar(0));
  v.colRange(5, 10).setTo(100);
  cv::Mat mask(10, 10, CV_8U, cv::Scalar(0));
  EXPECT_EQ(KittlerIllingworthThreshold(v, mask), 0.0);  // nothing selected
  EXPECT_THROW(KittlerIllingworthThreshold(v, cv::Mat(3, 3, CV_8U)), std::invalid_argument);
}

TEST(Curvature, IsZeroOnAPlaneAndSignedOnBumpsAndCreases) {
  const int w = 120, h = 80;
  const PinholeCamera cam = Camera(w, h);
  FeatureOptions o;
  cv::Mat plane(h, w, CV_32F, cv::Scalar(1.0f));
  cv::Mat valid;
  const cv::Mat k_plane = ComputeCurvature(plane, cam, o, &valid);
  EXPECT_LT(std::abs(k_plane.at<float>(40, 60)), 1e-4f);
  EXPECT_EQ(valid.at<std::uint8_t>(40, 60), 255);
  // A sphere cap bulging toward the camera is convex: positive; a V-groove (crease) negative.
  cv::Mat bump = plane.clone(), groove = plane.clone();
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const double X = (x - cam.cx) / cam.fx, Y = (y - cam.cy) / cam.fy;
      const double r2 = X * X + Y * Y;
      if (r2 < 0.0016)
        bump.at<float>(y, x) = static_cast<float>(1.0 - std::sqrt(0.0016 - r2) * 1.5);
      groove.at<float>(y, x) = static_cast<float>(1.0 - 0.5 * std::abs(X));  // valley
    }
  }
  EXPECT_GT(ComputeCurvature(bump, cam, o).at<float>(40, 60), 1e-3f);
  EXPECT_LT(ComputeCurvature(groove, cam, o).at<float>(40, 60), -1e-3f);
}

TEST(Curvature, ComputesOnlyTheMaskedPixelsWithTheFullNeighbourhoods) {
  const int w = 120, h = 80;
  const PinholeCamera cam = Camera(w, h);
  cv::Mat groove(h, w, CV_32F);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      groove.at<float>(y, x) = static_cast<float>(1.0 - 0.5 * std::abs((x - cam.cx) / cam.fx));
    }
  }
  cv::Mat valid_all, valid_part, n_all, n_part;
  const cv::Mat k_all = ComputeCurvature(groove, cam, FeatureOptions{}, &valid_all, &n_all);
  cv::Mat mask(h, w, CV_8U, cv::Scalar(0));
  mask(cv::Rect(50, 30, 20, 20)).setTo(255);
  const cv::Mat k_part =
      ComputeCurvature(groove, cam, FeatureOptions{}, &valid_part, &n_part, mask);
  EXPECT_EQ(cv::countNonZero(valid_part), 400);
  EXPECT_EQ(cv::countNonZero(valid_part != (valid_all & mask)), 0);
  EXPECT_EQ(cv::norm(k_part, k_all, cv::NORM_INF, mask), 0.0);
  cv::Mat rest = k_part.clone();
  rest.setTo(0, mask);
  EXPECT_EQ(cv::countNonZero(rest), 0);
  EXPECT_THROW(
      ComputeCurvature(groove, cam, FeatureOptions{}, nullptr, nullptr, cv::Mat(10, 10, CV_8U)),
      std::invalid_argument);
}

TEST(Curvature, MarksUnknownDepthInvalidAndRejectsWrongSizes) {
  const PinholeCamera cam = Camera(40, 30);
  cv::Mat d(30, 40, CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  cv::Mat valid;
  const cv::Mat k = ComputeCurvature(d, cam, FeatureOptions{}, &valid);
  EXPECT_EQ(cv::countNonZero(valid), 0);
  EXPECT_EQ(cv::countNonZero(k), 0);
  EXPECT_THROW(ComputeCurvature(cv::Mat(10, 10, CV_32F), cam, FeatureOptions{}),
               std::invalid_argument);
}

TEST(TextureBank, HasTheThesisBankSizeAndSeparatesTwoTextures) {
  FeatureOptions o;
  EXPECT_EQ(o.BankSize(), 72);  // 2 x 6 x 5 derivatives + 8 LoG + 4 Gaussians
  cv::Mat img(120, 160, CV_8U);
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      img.at<std::uint8_t>(y, x) = x < 80 ? static_cast<std::uint8_t>(128 + 60 * std::sin(x * 0.9))
                                          : static_cast<std::uint8_t>(128 + 60 * std::sin(y * 0.3));
    }
  }
  const auto bank = ComputeTextureBank(img, o, cv::Size(80, 60));
  ASSERT_EQ(bank.size(), 72u);
  EXPECT_EQ(bank[0].size(), cv::Size(80, 60));
  const cv::Mat proj = ProjectTexture(bank, cv::Mat(60, 80, CV_8U, cv::Scalar(255)), 3);
  const cv::Vec3f l = proj.at<cv::Vec3f>(30, 15), r = proj.at<cv::Vec3f>(30, 65);
  const cv::Vec3f l2 = proj.at<cv::Vec3f>(20, 20);
  EXPECT_GT(cv::norm(l - r), 5 * cv::norm(l - l2));
}

TEST(Appearance, ConvertsToLabAfterTheMedian) {
  cv::Mat img(20, 20, CV_8UC3, cv::Scalar(0, 0, 255));   // red
  img.at<cv::Vec3b>(10, 10) = cv::Vec3b(255, 255, 255);  // salt
  const cv::Mat lab = ComputeAppearance(img, FeatureOptions{});
  ASSERT_EQ(lab.type(), CV_8UC3);
  EXPECT_EQ(lab.at<cv::Vec3b>(10, 10), lab.at<cv::Vec3b>(5, 5));  // salt removed
  EXPECT_GT(lab.at<cv::Vec3b>(5, 5)[1], 170);                     // a* strongly red
  FeatureOptions bad;
  bad.median_ksize = 4;
  std::string e;
  EXPECT_FALSE(bad.IsValid(&e));
}

}  // namespace
}  // namespace armeye
