#include "armeye/core/camera.hpp"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

namespace armeye {
namespace {

PinholeCamera BaslerWithDistortion() {
  PinholeCamera c;
  c.width = 656;
  c.height = 491;
  c.fx = 1616;
  c.fy = 1610;
  c.cx = 327.5;
  c.cy = 245.0;
  c.distortion = {-0.21, 0.12, 0.001, -0.0007, 0.01};
  return c;
}

TEST(PinholeCamera, ProjectThenUnprojectReturnsThePointWithDistortion) {
  const PinholeCamera cam = BaslerWithDistortion();
  for (double x : {-0.08, 0.0, 0.05})
    for (double y : {-0.06, 0.0, 0.07}) {
      const Eigen::Vector3d p(x, y, 0.5);
      Eigen::Vector2d uv;
      ASSERT_TRUE(cam.Project(p, &uv));
      const Eigen::Vector3d back = cam.Unproject(uv, 0.5);
      EXPECT_NEAR((back - p).norm(), 0.0, 1e-9);
    }
}

TEST(PinholeCamera, ProjectAgreesWithOpenCvProjectPoints) {
  const PinholeCamera cam = BaslerWithDistortion();
  std::vector<cv::Point3d> object{{0.03, -0.02, 0.6}, {-0.09, 0.07, 0.45}};
  std::vector<cv::Point2d> image;
  cv::projectPoints(object, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv::Mat(cam.K()),
                    cv::Mat(1, 5, CV_64F, const_cast<double*>(cam.distortion.data())), image);
  for (std::size_t i = 0; i < object.size(); ++i) {
    Eigen::Vector2d uv;
    ASSERT_TRUE(cam.Project({object[i].x, object[i].y, object[i].z}, &uv));
    EXPECT_NEAR(uv.x(), image[i].x, 1e-9);
    EXPECT_NEAR(uv.y(), image[i].y, 1e-9);
  }
}

TEST(PinholeCamera, UndistortPixelInvertsDistortPixel) {
  const PinholeCamera cam = BaslerWithDistortion();
  const Eigen::Vector2d ideal(20.0, 470.0);
  const Eigen::Vector2d distorted = cam.DistortPixel(ideal);
  EXPECT_GT((distorted - ideal).norm(), 1.0);
  EXPECT_NEAR((cam.UndistortPixel(distorted) - ideal).norm(), 0.0, 1e-6);
}

TEST(PinholeCamera, RefusesToProjectPointsBehindTheCamera) {
  Eigen::Vector2d uv;
  EXPECT_FALSE(BaslerWithDistortion().Project({0.0, 0.0, -1.0}, &uv));
}

TEST(PinholeCamera, ReportsNonPositiveFocalLength) {
  PinholeCamera cam = BaslerWithDistortion();
  cam.fx = 0.0;
  std::string error;
  EXPECT_FALSE(cam.IsValid(&error));
  EXPECT_NE(error.find("focal length"), std::string::npos);
}

TEST(PinholeCamera, ScaledKeepsPixelCentresConsistent) {
  PinholeCamera cam = BaslerWithDistortion();
  cam.distortion = {};
  const PinholeCamera half = cam.Scaled(0.5);
  Eigen::Vector2d uv, uv_half;
  const Eigen::Vector3d p(0.02, -0.01, 0.7);
  cam.Project(p, &uv);
  half.Project(p, &uv_half);
  EXPECT_NEAR((uv.x() + 0.5) * 0.5 - 0.5, uv_half.x(), 1e-9);
  EXPECT_NEAR((uv.y() + 0.5) * 0.5 - 0.5, uv_half.y(), 1e-9);
}

TEST(DepthToPoints, ConstantDepthGivesAFrontoParallelPlaneAndNanForUnknown) {
  PinholeCamera cam = BaslerWithDistortion();
  cam.distortion = {};
  cv::Mat depth(cam.height, cam.width, CV_32F, cv::Scalar(0.5));
  depth.at<float>(10, 20) = std::numeric_limits<float>::quiet_NaN();
  depth.at<float>(11, 20) = 0.0f;
  const cv::Mat points = DepthToPointsCamera(depth, cam);
  const cv::Vec3f p = points.at<cv::Vec3f>(100, 200);
  EXPECT_FLOAT_EQ(p[2], 0.5f);
  EXPECT_NEAR(p[0], (200 - cam.cx) / cam.fx * 0.5, 1e-6);
  EXPECT_NEAR(p[1], (100 - cam.cy) / cam.fy * 0.5, 1e-6);
  EXPECT_TRUE(std::isnan(points.at<cv::Vec3f>(10, 20)[0]));
  EXPECT_TRUE(std::isnan(points.at<cv::Vec3f>(11, 20)[2]));
}

TEST(DepthToPoints, BaseFrameAppliesEquation26) {
  PinholeCamera cam = BaslerWithDistortion();
  cv::Mat depth(cam.height, cam.width, CV_32F, cv::Scalar(0.8));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1.0, -0.4).normalized()).matrix();
  T.translation() = Eigen::Vector3d(0.4, -1.2, 0.9);
  const cv::Mat pc = DepthToPointsCamera(depth, cam);
  const cv::Mat pb = DepthToPointsBase(depth, cam, T);
  const cv::Vec3f c = pc.at<cv::Vec3f>(300, 111), b = pb.at<cv::Vec3f>(300, 111);
  const Eigen::Vector3d expect = T * Eigen::Vector3d(c[0], c[1], c[2]);
  EXPECT_NEAR(b[0], expect.x(), 1e-5);
  EXPECT_NEAR(b[1], expect.y(), 1e-5);
  EXPECT_NEAR(b[2], expect.z(), 1e-5);
}

}  // namespace
}  // namespace armeye
