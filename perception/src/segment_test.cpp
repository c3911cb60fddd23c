#include "armeye/perception/segment.hpp"

#include <limits>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace armeye {
namespace {

struct Scene {
  SegmentInput in;
  cv::Mat truth;  // CV_16U
};

// A camera 0.8 m above a wood-textured table looking straight down, with `n` boxes (5 cm high,
// coloured) standing on it.
Scene TableWithBoxes(int n, std::uint32_t seed) {
  Scene s;
  const int w = 320, h = 240;
  s.in.camera.width = w;
  s.in.camera.height = h;
  s.in.camera.fx = s.in.camera.fy = 400;
  s.in.camera.cx = w / 2.0;
  s.in.camera.cy = h / 2.0;
  s.in.image = cv::Mat(h, w, CV_8UC3);
  s.in.depth_m = cv::Mat(h, w, CV_32F, cv::Scalar(0.8f));
  s.truth = cv::Mat(h, w, CV_16U, cv::Scalar(0));
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.0f, 3.0f);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const float g = 120 + 25 * std::sin(x * 0.15f + 3 * std::sin(y * 0.05f));
      s.in.image.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uchar>(g * 0.6f + noise(rng)),
                                                 cv::saturate_cast<uchar>(g * 0.8f + noise(rng)),
                                                 cv::saturate_cast<uchar>(g + noise(rng)));
    }
  }
  const cv::Rect boxes[] = {
      {40, 40, 70, 50}, {180, 60, 60, 80}, {90, 150, 80, 50}, {230, 170, 50, 45}};
  const cv::Vec3b colours[] = {{200, 60, 40}, {40, 180, 60}, {60, 60, 200}, {200, 200, 50}};
  for (int b = 0; b < n; ++b) {
    s.truth(boxes[b]).setTo(b + 1);
    s.in.depth_m(boxes[b]).setTo(0.75f);
    for (int y = boxes[b].y; y < boxes[b].br().y; ++y) {
      for (int x = boxes[b].x; x < boxes[b].br().x; ++x) {
        cv::Vec3b c = colours[b];
        for (int k = 0; k < 3; ++k) c[k] = cv::saturate_cast<uchar>(c[k] + noise(rng));
        s.in.image.at<cv::Vec3b>(y, x) = c;
      }
    }
  }
  return s;
}

double F1(const cv::Mat& truth, const cv::Mat& pred, int t, int p) {
  const double tp = cv::countNonZero((truth == t) & (pred == p));
  const double fp = cv::countNonZero((truth != t) & (pred == p));
  const double fn = cv::countNonZero((truth == t) & (pred != p));
  return tp > 0 ? 2 * tp / (2 * tp + fp + fn) : 0.0;
}

TEST(DetectSeeds, FindsOneSeedPerRaisedBoxAndABackground) {
  const Scene s = TableWithBoxes(3, 1);
  SegmentParams p;
  const cv::Mat grad = DepthGradientMagnitude(s.in.depth_m, 1.0f);
  const cv::Mat curv = ComputeCurvature(s.in.depth_m, s.in.camera, p.features);
  const SeedResult r = DetectSeeds(grad, curv, cv::Mat(grad.size(), CV_8U, cv::Scalar(255)), p);
  EXPECT_EQ(r.objects, 3);
  EXPECT_EQ(r.seeds.at<std::uint16_t>(5, 5), kBackgroundSeed);
  const std::uint16_t id = r.seeds.at<std::uint16_t>(65, 75);
  EXPECT_GE(id, 1);
  EXPECT_LE(id, 3);
  EXPECT_EQ(r.seeds.at<std::uint16_t>(41, 41), 0);  // the box edge is left to the cut
}

TEST(Segment, CutsEveryBoxWithHighF1) {
  const Scene s = TableWithBoxes(4, 2);
  SegmentParams params;
  params.depth_median_ksize = 1;  // exact synthetic steps (the median rounds this case; see report)
  const SegmentResult r = Segment(s.in, params);
  ASSERT_EQ(r.objects.size(), 4u);
  for (int t = 1; t <= 4; ++t) {
    // The predicted label covering the truth's centre.
    const cv::Rect b = cv::boundingRect(s.truth == t);
    const int p = r.labels.at<std::uint16_t>(b.y + b.height / 2, b.x + b.width / 2);
    ASSERT_GT(p, 0);
    EXPECT_GT(F1(s.truth, r.labels, t, p), 0.95) << "box " << t;
  }
  EXPECT_NEAR(r.objects[0].centroid_base_m.z(), 0.75, 0.01);  // identity pose: camera frame
}

TEST(Segment, FillsAPinholeOfUnknownDepthInsideAnObject) {
  // A 10x10 patch of a box's top with no depth (speckle of reconstructed depth) and the table's
  // colour: no candidate, appearance says table; a hole that small joins the box.
  Scene s = TableWithBoxes(1, 3);
  const cv::Rect pin(70, 60, 10, 10);  // inside box 1 {40, 40, 70, 50}; the cut alone leaves 12
  s.in.depth_m(pin).setTo(std::numeric_limits<float>::quiet_NaN());
  s.in.image(pin).setTo(s.in.image.at<cv::Vec3b>(5, 5));
  SegmentParams params;
  params.depth_median_ksize = 1;
  const SegmentResult r = Segment(s.in, params);
  ASSERT_EQ(r.objects.size(), 1u);
  EXPECT_EQ(cv::countNonZero(r.labels(pin) == 1), pin.area());
  EXPECT_GT(F1(s.truth, r.labels, 1, 1), 0.95);
}

TEST(Segment, LeavesTheCallersDepthUntouched) {
  const Scene s = TableWithBoxes(2, 6);
  const cv::Mat before = s.in.depth_m.clone();
  SegmentParams params;
  ASSERT_GT(params.depth_median_ksize, 1);  // the smoothing that once wrote into the input
  Segment(s.in, params);
  const cv::Mat same = (s.in.depth_m == before) | (s.in.depth_m != s.in.depth_m);
  EXPECT_EQ(cv::countNonZero(same), static_cast<int>(same.total()));
}

TEST(Segment, ReportsNoObjectsOnAnEmptyTable) {
  const Scene s = TableWithBoxes(0, 3);
  const SegmentResult r = Segment(s.in, SegmentParams{});
  EXPECT_TRUE(r.objects.empty());
  EXPECT_EQ(cv::countNonZero(r.labels), 0);
}

TEST(Segment, RejectsMismatchedDepthAndInvalidParams) {
  Scene s = TableWithBoxes(1, 4);
  SegmentParams bad;
  bad.T = -1;
  EXPECT_THROW(Segment(s.in, bad), std::invalid_argument);
  s.in.depth_m = cv::Mat(10, 10, CV_32F);
  EXPECT_THROW(Segment(s.in, SegmentParams{}), std::invalid_argument);
}

TEST(Segment, RefusesAConfidenceOfTheWrongSizeOrType) {
  Scene s = TableWithBoxes(1, 4);
  for (const cv::Mat& bad :
       {cv::Mat(10, 10, CV_32F, cv::Scalar(1.0f)), cv::Mat(s.in.depth_m.size(), CV_8U)}) {
    s.in.confidence = bad;
    try {
      Segment(s.in, SegmentParams{});
      ADD_FAILURE() << "no exception";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()),
                "segment: confidence must be empty or CV_32F (0..1) of the camera size");
    }
  }
}

TEST(ObjectProblem, CutHasNoHigherEnergyThanTheTruth) {
  const Scene s = TableWithBoxes(2, 5);
  const SegmentParams params;
  const ScenePreparation prep = PrepareScene(s.in, params);
  ASSERT_EQ(prep.objects.size(), 2u);
  GridMaxFlow<float> solver;
  for (const ObjectProblem& p : prep.objects) {
    const cv::Mat cut = CutObject(p, params.T, params.nu, &solver);
    // The truth restricted to the roi, with hard constraints applied.
    const cv::Point c(p.roi.x + p.roi.width / 2, p.roi.y + p.roi.height / 2);
    cv::Mat truth = (s.truth(p.roi) == s.truth.at<std::uint16_t>(c));
    truth.setTo(255, p.hard == 1);
    truth.setTo(0, p.hard == 2);
    EXPECT_LE(p.Energy(cut, params.T, params.nu), p.Energy(truth, params.T, params.nu) + 1e-3);
  }
}

TEST(SegmentParams, RoundTripsThroughKeyValues) {
  SegmentParams p;
  p.T = 0.123;
  p.min_seed_px = 77;
  SegmentParams q;
  for (const auto& [k, v] : SegmentParamsToKeyValues(p)) {
    std::string e;
    ASSERT_TRUE(SetSegmentParam(&q, k, v, &e)) << e;
  }
  EXPECT_EQ(q.T, 0.123);
  EXPECT_EQ(q.min_seed_px, 77);
  std::string e;
  EXPECT_FALSE(SetSegmentParam(&q, "no_such_key", 1, &e));
  EXPECT_NE(e.find("no_such_key"), std::string::npos);
  EXPECT_FALSE(SetSegmentParam(&q, "min_seed_px", 1.5, &e));
}

}  // namespace
}  // namespace armeye
