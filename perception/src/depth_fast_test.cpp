// The default method on synthetic scans with exact depth.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "armeye/perception/depth.hpp"
#include "depth_testing.hpp"

namespace armeye {
namespace {

using depth_testing::Patch;

struct Errors {
  double completeness = 0.0;  // share of gt pixels (away from edges) with an estimate
  double median_abs_m = 0.0;  // median |z - z_gt|
  double within_1pct = 0.0;   // share of estimated pixels within 1% of the truth
};

/// Errors over the ground-truth pixels at least `margin` px from the image border and from any
/// depth discontinuity of the ground truth.
Errors Compare(const cv::Mat& est, const cv::Mat& gt, int margin) {
  cv::Mat gt_valid = gt == gt;
  cv::Mat dz;
  cv::Mat g0 = gt.clone();
  g0.setTo(0.0f, ~gt_valid);
  cv::Mat gx, gy;
  cv::Sobel(g0, gx, CV_32F, 1, 0);
  cv::Sobel(g0, gy, CV_32F, 0, 1);
  cv::Mat edges = (cv::abs(gx) + cv::abs(gy)) > 0.02f;  // > 5 mm per pixel: a step
  cv::dilate(edges, edges, cv::Mat(), cv::Point(-1, -1), margin);
  std::vector<double> errs;
  int total = 0, within = 0;
  for (int y = margin; y < gt.rows - margin; ++y)
    for (int x = margin; x < gt.cols - margin; ++x) {
      const float g = gt.at<float>(y, x);
      if (!std::isfinite(g) || edges.at<std::uint8_t>(y, x)) continue;
      ++total;
      const float e = est.at<float>(y, x);
      if (!std::isfinite(e)) continue;
      errs.push_back(std::abs(e - g));
      within += std::abs(e - g) <= 0.01 * g ? 1 : 0;
    }
  Errors r;
  if (total == 0 || errs.empty()) return r;
  r.completeness = static_cast<double>(errs.size()) / total;
  std::nth_element(errs.begin(), errs.begin() + static_cast<std::ptrdiff_t>(errs.size() / 2),
                   errs.end());
  r.median_abs_m = errs[errs.size() / 2];
  r.within_1pct = static_cast<double>(within) / static_cast<double>(errs.size());
  return r;
}

Scan LineScan(const std::vector<Patch>& patches, int frames = 17) {
  return depth_testing::RenderScan(
      patches, depth_testing::ThesisCamera(0.5),
      depth_testing::LinePoses(frames, 0.01, Eigen::Isometry3d::Identity()), frames / 2);
}

TEST(FastDepth, RecoversAFrontoParallelPlaneToASubMillimetre) {
  const Scan s = LineScan({depth_testing::FrontoParallel(0.5)});
  const DepthResult r = ReconstructDepth(s);
  const Errors e = Compare(r.depth_m, s.ref().gt_depth_m, 8);
  EXPECT_GT(e.completeness, 0.98);
  EXPECT_LT(e.median_abs_m, 0.0005);
  EXPECT_GT(e.within_1pct, 0.99);
}

TEST(FastDepth, RecoversASlantedPlane) {
  Patch p;
  p.origin = Eigen::Vector3d(0, 0, 0.55);
  const double a = 35.0 * M_PI / 180.0;
  p.e1 = Eigen::Vector3d(std::cos(a), 0, std::sin(a));  // depth grows to the right
  const Scan s = LineScan({p});
  const DepthResult r = ReconstructDepth(s);
  const Errors e = Compare(r.depth_m, s.ref().gt_depth_m, 8);
  EXPECT_GT(e.completeness, 0.95);
  EXPECT_LT(e.median_abs_m, 0.001);
  EXPECT_GT(e.within_1pct, 0.97);
}

TEST(FastDepth, KeepsAStepEdgeSharp) {
  Patch back = depth_testing::FrontoParallel(0.6, 0.003, 1);
  Patch front = depth_testing::FrontoParallel(0.45, 0.003, 2);
  front.origin.x() = -0.1;  // covers x in [-0.2, 0]: the left half of the view
  front.half_u_m = 0.1;
  const Scan s = LineScan({back, front});
  const DepthResult r = ReconstructDepth(s);
  const Errors e = Compare(r.depth_m, s.ref().gt_depth_m, 4);
  EXPECT_GT(e.completeness, 0.95);
  EXPECT_LT(e.median_abs_m, 0.001);
  EXPECT_GT(e.within_1pct, 0.97);
  // Across the edge (row through the middle), pixels 4 px either side are on the right surface.
  const int y = s.camera.height / 2;
  const int edge_x = static_cast<int>(std::lround(s.camera.cx));
  EXPECT_NEAR(r.depth_m.at<float>(y, edge_x - 4), 0.45, 0.005);
  EXPECT_NEAR(r.depth_m.at<float>(y, edge_x + 4), 0.6, 0.006);
}

TEST(FastDepth, FindsTheDepthRangeOnARepetitiveCheckerTexture) {
  // Checker squares of 2 cm at 0.6 m repeat every 54 px at this scale, and the widest view moves
  // 108 px: tracking into it directly locks onto another repetition (a range far off the truth).
  Patch p = depth_testing::FrontoParallel(0.6, 0.003, 3);
  p.checker_m = 0.02;
  const Scan s = LineScan({p});
  const DepthResult r = ReconstructDepth(s);
  EXPECT_LT(r.min_depth_m, 0.6);
  EXPECT_GT(r.max_depth_m, 0.6);
  const Errors e = Compare(r.depth_m, s.ref().gt_depth_m, 8);
  EXPECT_GT(e.completeness, 0.95);
  EXPECT_LT(e.median_abs_m, 0.003);  // 2.5 px of the widest view's disparity: flat squares
}

TEST(FastDepth, KeepsTheFartherSurfaceUpToItsOcclusionEdge) {
  // A box face 12 cm in front of a plane: the coarse levels' wide windows spread the nearer
  // surface over the farther one next to it unless the edge is resolved at full resolution.
  Patch back = depth_testing::FrontoParallel(0.62, 0.003, 4);
  Patch front = depth_testing::FrontoParallel(0.5, 0.003, 5);
  front.half_u_m = 0.04;
  front.half_v_m = 0.04;
  const Scan s = LineScan({back, front});
  const DepthResult r = ReconstructDepth(s);
  const cv::Mat& gt = s.ref().gt_depth_m;
  int near_edge = 0, wrong = 0;
  for (int y = 0; y < gt.rows; ++y)
    for (int x = 0; x < gt.cols; ++x) {
      const float g = gt.at<float>(y, x), z = r.depth_m.at<float>(y, x);
      if (!(g > 0.6f)) continue;  // the farther plane only
      // Within 10 px of the front face's left or right edge, on its rows.
      const double X = (x - s.camera.cx) / s.camera.fx * 0.5,
                   Y = (y - s.camera.cy) / s.camera.fy * 0.5;
      if (std::abs(Y) > 0.035 || std::abs(std::abs(X) - 0.04) * s.camera.fx / 0.5 > 10.0) continue;
      ++near_edge;
      wrong += !(std::abs(z - g) < 0.01f) ? 1 : 0;
    }
  ASSERT_GT(near_edge, 500);
  EXPECT_LT(static_cast<double>(wrong) / near_edge, 0.05);  // 0.099 without ResolveEdges
}

TEST(FastDepth, GivesAnUntexturedFaceThePlaneItsTexturedEdgesAgreeOn) {
  // A plane slanted by 35 deg with an untextured 10 x 8 cm centre in a textured frame, seen
  // without sensor noise (as in a compressed image): nothing inside constrains the depth.
  Patch p;
  p.origin = Eigen::Vector3d(0, 0, 0.55);
  const double a = 35.0 * M_PI / 180.0;
  p.e1 = Eigen::Vector3d(std::cos(a), 0, std::sin(a));
  p.flat_half_u_m = 0.05;
  p.flat_half_v_m = 0.04;
  const Scan s = depth_testing::RenderScan(
      {p}, depth_testing::ThesisCamera(0.5),
      depth_testing::LinePoses(17, 0.01, Eigen::Isometry3d::Identity()), 8, 0.0);
  const cv::Mat& gt = s.ref().gt_depth_m;
  const PinholeCamera& cam = s.camera;
  // Relative errors over the pixels 5 mm inside the untextured face.
  auto inside_errors = [&](const DepthResult& r, std::vector<float>* conf) {
    std::vector<double> errs;
    for (int y = 0; y < gt.rows; ++y)
      for (int x = 0; x < gt.cols; ++x) {
        const float g = gt.at<float>(y, x);
        if (!std::isfinite(g)) continue;
        const Eigen::Vector3d X(g * (x - cam.cx) / cam.fx, g * (y - cam.cy) / cam.fy, g);
        const Eigen::Vector3d q = X - p.origin;
        if (std::abs(q.dot(p.e1)) > 0.045 || std::abs(q.dot(p.e2)) > 0.035) continue;
        const float z = r.depth_m.at<float>(y, x);
        errs.push_back(std::isfinite(z) ? std::abs(z - g) / g : 1.0);
        if (conf) conf->push_back(r.confidence.at<float>(y, x));
      }
    std::sort(errs.begin(), errs.end());
    return errs;
  };
  std::vector<float> conf;
  const std::vector<double> filled = inside_errors(ReconstructDepth(s), &conf);
  DepthOptions off;
  off.fill_flat_planes = false;
  const std::vector<double> propagated = inside_errors(ReconstructDepth(s, off), nullptr);
  ASSERT_GT(filled.size(), 2000u);
  const auto at = [](const std::vector<double>& v, double q) {
    return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
  };
  EXPECT_LT(at(filled, 0.5), 0.001);  // 0.05 % measured
  EXPECT_LT(at(filled, 0.95), 0.002);
  // Flagged as a guess from the edges.
  EXPECT_NEAR(*std::max_element(conf.begin(), conf.end()), 0.2f, 1e-6f);
  // Without the fill most of the face has no estimate (too little confidence) or a wrong one.
  EXPECT_GT(at(propagated, 0.5), 0.01);
}

TEST(FastDepth, WorksOnATwoViewScan) {
  const Scan s = LineScan({depth_testing::FrontoParallel(0.5)}, 2);
  const DepthResult r = ReconstructDepth(s);
  const Errors e = Compare(r.depth_m, s.ref().gt_depth_m, 8);
  EXPECT_GT(e.completeness, 0.95);
  EXPECT_LT(e.median_abs_m, 0.002);
}

TEST(FastDepth, HonoursAGivenDepthRange) {
  const Scan s = LineScan({depth_testing::FrontoParallel(0.5)}, 5);
  DepthOptions o;
  o.min_depth_m = 0.3;
  o.max_depth_m = 0.9;
  const DepthResult r = ReconstructDepth(s, o);
  EXPECT_DOUBLE_EQ(r.min_depth_m, 0.3);
  EXPECT_DOUBLE_EQ(r.max_depth_m, 0.9);
  EXPECT_LT(Compare(r.depth_m, s.ref().gt_depth_m, 8).median_abs_m, 0.002);
}

TEST(FastDepth, HandlesGeneralSixDofMotion) {
  // Five frames around the reference with rotations of a few degrees and 5-10 cm baselines.
  std::vector<Eigen::Isometry3d> poses;
  const double shifts[5][3] = {
      {-0.08, 0.02, 0.0}, {-0.04, -0.03, 0.02}, {0, 0, 0}, {0.05, 0.03, -0.02}, {0.1, -0.01, 0.01}};
  for (int i = 0; i < 5; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translate(Eigen::Vector3d(shifts[i][0], shifts[i][1], shifts[i][2]));
    T.rotate(Eigen::AngleAxisd(0.03 * (i - 2), Eigen::Vector3d(0.3, 1.0, 0.2).normalized()));
    poses.push_back(T);
  }
  Patch p = depth_testing::FrontoParallel(1.0, 0.006);
  const Scan s = depth_testing::RenderScan({p}, depth_testing::ThesisCamera(0.5), poses, 2);
  const DepthResult r = ReconstructDepth(s);
  const Errors e = Compare(r.depth_m, s.ref().gt_depth_m, 8);
  EXPECT_GT(e.completeness, 0.9);
  EXPECT_LT(e.median_abs_m, 0.004);
}

TEST(FastDepth, ReportsNoDepthNearTheEpipoleOfAForwardMotionWhereNoViewCanResolveIt) {
  // Frames 5 and 10 cm behind and ahead of the reference on its optical axis (with a slight
  // sideways drift): the epipoles sit near the image centre. At 1 m a 10 % change of depth moves
  // a point r px from them by about 0.1 m * 0.1 * r px / 1 m, under half a pixel within ~50 px.
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < 5; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translate(Eigen::Vector3d(0.0005 * (i - 2), 0.0, 0.05 * (i - 2)));
    poses.push_back(T);
  }
  const PinholeCamera cam = depth_testing::ThesisCamera(0.5);
  const Scan s =
      depth_testing::RenderScan({depth_testing::FrontoParallel(1.0, 0.006)}, cam, poses, 2);
  DepthOptions all;
  all.depth_resolution_fraction = 0.0;
  const DepthResult kept = ReconstructDepth(s, all);
  const DepthResult r = ReconstructDepth(s);
  auto share_with_depth = [&](const DepthResult& d, double r_lo, double r_hi) {
    int n = 0, with = 0;
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) {
        const double rad = std::hypot(x - cam.cx, y - cam.cy);
        if (rad < r_lo || rad > r_hi) continue;
        ++n;
        with += std::isfinite(d.depth_m.at<float>(y, x)) ? 1 : 0;
      }
    return static_cast<double>(with) / std::max(n, 1);
  };
  // Without the rule the centre holds (unresolvable) estimates; with it, none.
  EXPECT_GT(share_with_depth(kept, 0, 25), 0.5);
  EXPECT_LT(share_with_depth(r, 0, 25), 0.02);
  // Away from the epipole the depth is kept, and right.
  EXPECT_GT(share_with_depth(r, 80, 120), 0.9);
  cv::Mat outer = r.depth_m.clone();
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x)
      if (std::hypot(x - cam.cx, y - cam.cy) < 80) outer.at<float>(y, x) = NAN;
  EXPECT_LT(Compare(outer, s.ref().gt_depth_m, 8).median_abs_m, 0.01);
}

TEST(DepthOptions, RefusesADepthResolutionFractionOutsideZeroToOne) {
  DepthOptions o;
  o.depth_resolution_fraction = 1.0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("depth_resolution_fraction"), std::string::npos);
  o.depth_resolution_fraction = -0.1;
  EXPECT_FALSE(o.IsValid(nullptr));
  o.depth_resolution_fraction = 0.0;
  EXPECT_TRUE(o.IsValid(nullptr));
}

}  // namespace
}  // namespace armeye
