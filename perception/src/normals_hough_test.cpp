#include "armeye/perception/normals.hpp"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "armeye/core/camera.hpp"
#include "armeye/perception/features.hpp"

namespace armeye {
namespace {

Eigen::Vector3d N(double x, double y, double z) {
  return Eigen::Vector3d(x, y, z).normalized();
}

TEST(Junction, ClassifiesKnownConcaveConvexAndUndeterminedPairs) {
  // Camera at the origin looking along +z; normals face the camera (out of the surfaces).
  const Eigen::Vector3d pi(-0.01, 0, 1.0), pj(0.01, 0, 1.0);
  // A valley (object meeting the table): the normal rays meet in front of both points.
  EXPECT_EQ(ClassifyJunction(pi, N(0.5, 0, -1), pj, N(-0.5, 0, -1)), JunctionType::kConcave);
  // A ridge (an object's own edge): they meet behind both points.
  EXPECT_EQ(ClassifyJunction(pi, N(-0.5, 0, -1), pj, N(0.5, 0, -1)), JunctionType::kConvex);
  // One smooth surface: parallel normals.
  EXPECT_EQ(ClassifyJunction(pi, N(0, 0, -1), pj, N(0, 0, -1)), JunctionType::kUndetermined);
  // A step: closest approach in front of one point and behind the other.
  EXPECT_EQ(ClassifyJunction({0, 0, 1.0}, N(0, 0, -1), {0.01, 0, 0.9}, N(1, 0, -1)),
            JunctionType::kUndetermined);
  EXPECT_DOUBLE_EQ(NormalAngleCost(N(0, 0, 1), N(0, 0, -1)), 0.0);  // eq. 4.11
  EXPECT_NEAR(NormalAngleCost(N(1, 0, 0), N(0, 0, 1)), 1.0, 1e-12);
}

// Depth of a ridge: two planes meeting along column `crease`, tilted 35 degrees either way.
cv::Mat RidgeDepth(const PinholeCamera& cam, int crease) {
  cv::Mat d(cam.height, cam.width, CV_32F);
  const double t = std::tan(35 * M_PI / 180);
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      // z = 1 + t |X - Xc| on the ray of pixel x: solve for z with X = (x - cx) z / fx.
      const double a = (x - cam.cx) / cam.fx, ac = (crease - cam.cx) / cam.fx;
      const double side = x >= crease ? 1.0 : -1.0;
      // Crease line X = ac (at z = 1); z = 1 + t side (a z - ac) -> z (1 - t side a) = 1 - t side
      // ac.
      d.at<float>(y, x) = static_cast<float>((1 - t * side * ac) / (1 - t * side * a));
    }
  }
  return d;
}

/// The 64x48 camera of these tests (fx = fy = 300 px, centred).
PinholeCamera SmallCamera() {
  PinholeCamera cam;
  cam.width = 64;
  cam.height = 48;
  cam.fx = cam.fy = 300;
  cam.cx = 31.5;
  cam.cy = 23.5;
  return cam;
}

TEST(HoughNormals, KeepTheCreaseSharpWhereLeastSquaresBlurIt) {
  const PinholeCamera cam = SmallCamera();
  const int crease = 32;
  const cv::Mat depth = RidgeDepth(cam, crease);
  const cv::Mat pts = DepthToPointsCamera(depth, cam);
  const cv::Mat hough = HoughNormals(pts, {});
  FeatureOptions fo;
  cv::Mat ls;
  ComputeCurvature(depth, cam, fo, nullptr, &ls);
  const double t = 35 * M_PI / 180;
  const Eigen::Vector3d right(std::sin(t), 0, -std::cos(t));  // true normal right of the crease
  auto angle_deg = [&](const cv::Mat& n, int x, int y) {
    const cv::Vec3f v = n.at<cv::Vec3f>(y, x);
    return std::acos(std::min(1.0, std::abs(right.dot(Eigen::Vector3d(v[0], v[1], v[2]))))) * 180 /
           M_PI;
  };
  double hough_err = 0, ls_err = 0;
  for (int y = 10; y < 38; ++y) {
    hough_err = std::max(hough_err, angle_deg(hough, crease + 2, y));
    ls_err = std::max(ls_err, angle_deg(ls, crease + 2, y));
  }
  EXPECT_LT(hough_err, 4.0);
  EXPECT_GT(ls_err, 2 * hough_err);
  // Far from the crease both agree with the plane.
  EXPECT_LT(angle_deg(hough, crease + 12, 24), 2.0);
}

TEST(HoughNormals, GiveEachPixelTheSameNormalWhateverTheMask) {
  const PinholeCamera cam = SmallCamera();
  const cv::Mat pts = DepthToPointsCamera(RidgeDepth(cam, 32), cam);
  const cv::Mat all = HoughNormals(pts, {});
  cv::Mat mask(pts.size(), CV_8U, cv::Scalar(0));
  cv::rectangle(mask, cv::Rect(20, 10, 25, 20), cv::Scalar(255), -1);
  const cv::Mat part = HoughNormals(pts, {}, mask);
  int compared = 0;
  for (int y = 0; y < pts.rows; ++y) {
    for (int x = 0; x < pts.cols; ++x) {
      const cv::Vec3f a = all.at<cv::Vec3f>(y, x), b = part.at<cv::Vec3f>(y, x);
      if (!mask.at<std::uint8_t>(y, x)) {
        EXPECT_TRUE(std::isnan(b[0]));
        continue;
      }
      ASSERT_TRUE(std::isfinite(a[0]));
      EXPECT_EQ(a, b) << "at " << x << ", " << y;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 25 * 20);
  // A plane: every triangle votes for one bin, so drawing stops early; the normal is the plane's.
  HoughNormalOptions o;
  o.triangles = 1000;
  const cv::Vec3f n = HoughNormals(pts, o).at<cv::Vec3f>(24, 50);
  const double t = 35 * M_PI / 180;
  EXPECT_NEAR(std::abs(n[0] * std::sin(t) - n[2] * std::cos(t)), 1.0, 1e-3);
}

TEST(HoughNormals, LeavesUnknownDepthAndMaskedPixelsNaN) {
  cv::Mat pts(20, 20, CV_32FC3, cv::Scalar::all(std::nanf("")));
  cv::Mat mask(20, 20, CV_8U, cv::Scalar(255));
  const cv::Mat n = HoughNormals(pts, {}, mask);
  EXPECT_TRUE(std::isnan(n.at<cv::Vec3f>(10, 10)[0]));
  HoughNormalOptions o;
  o.triangles = 0;
  EXPECT_THROW(HoughNormals(pts, o), std::invalid_argument);
}

}  // namespace
}  // namespace armeye
