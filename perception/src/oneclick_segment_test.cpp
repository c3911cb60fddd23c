#include "armeye/perception/segment_oneclick.hpp"

#include <limits>
#include <random>

#include <Eigen/Eigenvalues>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace armeye {
namespace {

struct Scene {
  SegmentInput in;
  cv::Mat truth;  // CV_8U 255 = the box
};

// A camera 0.8 m above a textured table looking straight down at one coloured box (5 cm high).
// With `featureless`, no box: a uniform, untextured table (nothing to segment).
Scene TableWithBox(bool featureless, std::uint32_t seed) {
  Scene s;
  const int w = 240, h = 180;
  s.in.camera.width = w;
  s.in.camera.height = h;
  s.in.camera.fx = s.in.camera.fy = 300;
  s.in.camera.cx = w / 2.0 - 0.5;
  s.in.camera.cy = h / 2.0 - 0.5;
  s.in.image = cv::Mat(h, w, CV_8UC3);
  s.in.depth_m = cv::Mat(h, w, CV_32F, cv::Scalar(0.8f));
  s.truth = cv::Mat(h, w, CV_8U, cv::Scalar(0));
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.0f, featureless ? 1.0f : 3.0f);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const float g =
          featureless ? 120.0f : 120 + 25 * std::sin(x * 0.15f + 3 * std::sin(y * 0.05f));
      s.in.image.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uchar>(g * 0.6f + noise(rng)),
                                                 cv::saturate_cast<uchar>(g * 0.8f + noise(rng)),
                                                 cv::saturate_cast<uchar>(g + noise(rng)));
    }
  }
  if (!featureless) {
    const cv::Rect box(90, 60, 60, 50);
    s.truth(box).setTo(255);
    s.in.depth_m(box).setTo(0.75f);
    for (int y = box.y; y < box.br().y; ++y) {
      for (int x = box.x; x < box.br().x; ++x) {
        cv::Vec3b c(200, 60, 40);
        for (int k = 0; k < 3; ++k) c[k] = cv::saturate_cast<uchar>(c[k] + noise(rng));
        s.in.image.at<cv::Vec3b>(y, x) = c;
      }
    }
  }
  return s;
}

double F1(const cv::Mat& truth, const cv::Mat& pred) {
  const double tp = cv::countNonZero(truth & pred);
  const double fp = cv::countNonZero(~truth & pred);
  const double fn = cv::countNonZero(truth & ~pred);
  return tp > 0 ? 2 * tp / (2 * tp + fp + fn) : 0.0;
}

TEST(SegmentAtPixel, CutsTheClickedBoxWithEveryMethod) {
  const Scene s = TableWithBox(false, 1);
  for (OneClickMethod m :
       {OneClickMethod::kChapter4, OneClickMethod::kChapter3, OneClickMethod::kBk2010}) {
    OneClickOptions o;
    o.method = m;
    o.depth_median_ksize = 1;
    const OneClickResult r = SegmentAtPixel(s.in, 120, 85, o);
    EXPECT_GT(F1(s.truth, r.mask), 0.9) << OneClickMethodName(m);
    EXPECT_FALSE(r.history.empty());
    EXPECT_GT(r.points, 0);
    EXPECT_NEAR(r.centroid_base_m.z(), 0.75, 0.01) << OneClickMethodName(m);
    if (m == OneClickMethod::kChapter4) {
      for (const auto& L : r.metrics) {
        EXPECT_TRUE(L.allFinite());
        EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d>(L).eigenvalues().minCoeff(),
                  -1e-9);
      }
      EXPECT_FALSE(r.unary_llr.empty());
    }
  }
}

TEST(SegmentAtPixel, DetectsACollapseAndRecoversWithAHardSeed) {
  // Nothing distinguishes the object seed from the ring (figure 4.11): without the ellipsoid the
  // unaries carry no information, and with a strong smoothness term (small T) every edge around
  // the seed costs more than dropping the region, so the cut collapses to nothing.
  const Scene s = TableWithBox(true, 2);
  OneClickOptions o;
  o.depth_median_ksize = 1;
  o.ellipsoid_weight = 0;
  o.T = 1e-4;
  const OneClickResult r = SegmentAtPixel(s.in, 120, 90, o);
  EXPECT_TRUE(r.collapse_detected);
  EXPECT_EQ(r.outcome, OneClickOutcome::kCollapseRecovered);
  EXPECT_GT(r.pixels, 0);
  ASSERT_FALSE(r.history.empty());
  EXPECT_NE(r.history.front().event.find("collapse"), std::string::npos);
  EXPECT_NE(r.message.find("collapsed"), std::string::npos);
}

TEST(SegmentAtPixel, RejectsSeedsOutsideTheImageOrWithoutDepth) {
  Scene s = TableWithBox(false, 3);
  OneClickOptions o;
  try {
    SegmentAtPixel(s.in, 240, 10, o);
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("outside the 240x180 image"), std::string::npos);
  }
  s.in.depth_m(cv::Rect(0, 0, 20, 20)).setTo(std::numeric_limits<float>::quiet_NaN());
  try {
    SegmentAtPixel(s.in, 8, 8, o);
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no valid depth"), std::string::npos);
  }
  o.background_outer_m = 0.05;  // inside the inner sphere
  EXPECT_THROW(SegmentAtPixel(s.in, 120, 85, o), std::invalid_argument);
}

TEST(OneClickMethod, NamesRoundTrip) {
  for (OneClickMethod m :
       {OneClickMethod::kChapter4, OneClickMethod::kChapter3, OneClickMethod::kBk2010}) {
    OneClickMethod back = OneClickMethod::kChapter4;
    ASSERT_TRUE(ParseOneClickMethod(OneClickMethodName(m), &back));
    EXPECT_EQ(back, m);
  }
  OneClickMethod x;
  EXPECT_FALSE(ParseOneClickMethod("ch5", &x));
}

}  // namespace
}  // namespace armeye
