#include "armeye/perception/segment_eval.hpp"

#include <gtest/gtest.h>

#include "armeye/perception/segment_learn.hpp"

namespace armeye {
namespace {

cv::Mat Labels() {
  cv::Mat l(100, 100, CV_16U, cv::Scalar(0));
  l(cv::Rect(10, 10, 30, 30)).setTo(1);
  l(cv::Rect(60, 60, 20, 20)).setTo(2);
  return l;
}

TEST(EvaluateSegmentation, ScoresAPerfectSegmentationAsOne) {
  const cv::Mat t = Labels();
  const SegmentationScore s = EvaluateSegmentation(t, t);
  EXPECT_EQ(s.true_positives, 2);
  EXPECT_EQ(s.false_positives, 0);
  EXPECT_DOUBLE_EQ(s.mean_f1, 1.0);
  EXPECT_DOUBLE_EQ(s.mean_boundary_px, 0.0);
  EXPECT_DOUBLE_EQ(s.detection_recall, 1.0);
}

TEST(EvaluateSegmentation, CountsSpillMissesAndSplitsByTheThesisRules) {
  const cv::Mat t = Labels();
  cv::Mat p(100, 100, CV_16U, cv::Scalar(0));
  p(cv::Rect(10, 10, 30, 33)).setTo(7);  // object 1 spilling 3 rows onto the background
  p(cv::Rect(85, 5, 10, 10)).setTo(8);   // a region on no object
  const SegmentationScore s = EvaluateSegmentation(t, p);
  ASSERT_EQ(s.objects.size(), 2u);
  EXPECT_EQ(s.objects[0].predicted_id, 7);
  EXPECT_NEAR(s.objects[0].precision, 900.0 / 990.0, 1e-9);
  EXPECT_DOUBLE_EQ(s.objects[0].recall, 1.0);
  EXPECT_NEAR(s.objects[0].max_boundary_px, 3.0, 1e-6);
  EXPECT_EQ(s.objects[1].predicted_id, 0);  // object 2 missed
  EXPECT_EQ(s.false_negatives, 1);
  EXPECT_EQ(s.false_positives, 1);
  EXPECT_DOUBLE_EQ(s.detection_precision, 0.5);
  // One object detected in two parts: one true positive, the other part a false positive.
  cv::Mat split(100, 100, CV_16U, cv::Scalar(0));
  split(cv::Rect(10, 10, 30, 18)).setTo(1);
  split(cv::Rect(10, 28, 30, 12)).setTo(2);
  const SegmentationScore s2 = EvaluateSegmentation(t, split);
  EXPECT_EQ(s2.true_positives, 1);
  EXPECT_EQ(s2.false_positives, 1);
  EXPECT_EQ(s2.objects[0].predicted_id, 1);
  EXPECT_NEAR(s2.objects[0].recall, 0.6, 1e-9);
}

TEST(EvaluateSegmentation, RejectsMismatchedMaps) {
  EXPECT_THROW(EvaluateSegmentation(Labels(), cv::Mat(10, 10, CV_16U)), std::invalid_argument);
  EXPECT_THROW(EvaluateSegmentation(Labels(), cv::Mat(100, 100, CV_8U)), std::invalid_argument);
}

// A problem where the unaries alone favour a blob and the pairwise term decides its edge: with a
// large T (weak smoothing) noise pixels flip; learning must find an omega whose cut is right.
LearnSample NoisySquare(std::uint32_t seed) {
  const int w = 40, h = 40;
  LearnSample s;
  ObjectProblem& p = s.problem;
  p.roi = cv::Rect(0, 0, w, h);
  p.hard = cv::Mat(h, w, CV_8U, cv::Scalar(0));
  p.hard(cv::Rect(18, 18, 4, 4)).setTo(1);
  p.hard.row(0).setTo(2);
  p.hard.row(h - 1).setTo(2);
  p.hard.col(0).setTo(2);
  p.hard.col(w - 1).setTo(2);
  s.truth = cv::Mat(h, w, CV_8U, cv::Scalar(0));
  s.truth(cv::Rect(10, 10, 20, 20)).setTo(255);
  p.cost_object = cv::Mat(h, w, CV_32F);
  p.cost_background = cv::Mat(h, w, CV_32F);
  p.distance = cv::Mat(h, w, CV_32FC4, cv::Scalar::all(0));
  cv::RNG rng(seed);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const bool in = s.truth.at<std::uint8_t>(y, x) != 0;
      const float n = static_cast<float>(rng.gaussian(1.5));
      p.cost_object.at<float>(y, x) = (in ? 0.0f : 1.0f) + n;
      p.cost_background.at<float>(y, x) = (in ? 1.0f : 0.0f) - n;
      for (int c = 0; c < 4; ++c) {
        const int k = 4 + c, nx = x + kGridDx[k], ny = y + kGridDy[k];
        if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
        const bool crosses = in != (s.truth.at<std::uint8_t>(ny, nx) != 0);
        p.distance.at<cv::Vec4f>(y, x)[c] = crosses ? 20.0f : 0.5f;  // an edge on the boundary
      }
    }
  }
  return s;
}

TEST(LearnEnergyParams, MovesOmegaSoTheCutsMatchTheTruth) {
  std::vector<LearnSample> samples = {NoisySquare(1), NoisySquare(2), NoisySquare(3)};
  LearnOptions o;
  o.T0 = 5.0;  // far too little smoothing: noisy cuts
  o.nu0 = 1.0;
  GridMaxFlow<float> solver;
  auto error = [&](double T, double nu) {
    double e = 0;
    for (const LearnSample& s : samples) {
      const cv::Mat cut = CutObject(s.problem, T, nu, &solver);
      e += cv::countNonZero(cut != s.truth) / 1600.0;
    }
    return e / samples.size();
  };
  const double before = error(o.T0, o.nu0);
  const LearnResult r = LearnEnergyParams(samples, o);
  ASSERT_FALSE(r.rounds.empty());
  EXPECT_GT(r.rounds.front().wrong, 0);
  EXPECT_LT(error(r.T, r.nu), 0.5 * before);
  EXPECT_LT(r.T, o.T0);
}

TEST(LearnEnergyParams, RejectsStartValuesOutsideTheBounds) {
  LearnOptions o;
  o.T0 = 100;
  EXPECT_THROW(LearnEnergyParams({}, o), std::invalid_argument);
}

}  // namespace
}  // namespace armeye
