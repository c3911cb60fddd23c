// Supporting-plane seeds (SeedMethod::kPlane) on constructed depth: an oblique camera over a
// table, objects whose base blends smoothly into the table (as in reconstructed depth).
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "armeye/perception/segment.hpp"

namespace armeye {
namespace {

PinholeCamera SmallCamera() {
  PinholeCamera c;
  c.width = 320;
  c.height = 240;
  c.fx = c.fy = 400;
  c.cx = 160;
  c.cy = 120;
  return c;
}

// Depth (z, metres) of a table seen by a camera 0.8 m above it, pitched 30 degrees from straight
// down, plus objects: `height_m(x, y)` in metres above the table along its normal (approximated
// per pixel by moving the table point toward the camera along the table normal). Depth noise
// 0.5 mm, fixed stream.
template <typename HeightFn>
cv::Mat TableDepth(const PinholeCamera& cam, HeightFn height_m, std::uint32_t seed) {
  const double pitch = 30.0 * 3.14159265358979 / 180.0;
  // Table normal in the camera frame (pointing toward the camera) and its distance.
  const Eigen::Vector3d n(0, std::sin(pitch), -std::cos(pitch));
  const double d = 0.8;  // n . p + d = 0 on the table
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.0005);
  cv::Mat depth(cam.size(), CV_32F);
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      const Eigen::Vector3d ray = cam.UnprojectRay(Eigen::Vector2d(x, y));
      // Surface at height h: n . p + d = h.
      const double h = height_m(x, y);
      const double t = (h - d) / n.dot(ray);
      depth.at<float>(y, x) = static_cast<float>(t * ray.z() + noise(rng));
    }
  }
  return depth;
}

struct Features {
  cv::Mat depth, gradient, curvature, valid;
};

Features Compute(const PinholeCamera& cam, const cv::Mat& depth, const SegmentParams& p) {
  Features f;
  f.depth = depth;
  f.gradient = DepthGradientMagnitude(depth, 1.0f);
  f.curvature = ComputeCurvature(depth, cam, p.features);
  f.valid = cv::Mat(depth.size(), CV_8U, cv::Scalar(255));
  return f;
}

SeedResult PlaneSeeds(const PinholeCamera& cam, const Features& f, const SegmentParams& p) {
  return DetectSeedsOnPlane(f.depth, cam, f.gradient, f.curvature, f.valid, p);
}

// Smooth step from 0 (at distance <= 0 outside the rectangle's edge) to 1 (ramp_px inside).
double Ramp(int x, int y, const cv::Rect& r, double ramp_px) {
  const double inside = std::min({x - r.x, r.br().x - 1 - x, y - r.y, r.br().y - 1 - y}) + 0.0;
  const double t = std::clamp(inside / ramp_px, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

TEST(DetectSeedsOnPlane, FindsAnObjectWhoseBaseContourIsOpen) {
  const PinholeCamera cam = SmallCamera();
  const cv::Rect box(120, 80, 70, 60);
  // A 4 cm object whose sides ramp over 15 px: no depth step and a weak crease at its base.
  const cv::Mat depth = TableDepth(
      cam, [&](int x, int y) { return 0.04 * Ramp(x, y, box, 15.0); }, 1);
  const SegmentParams p;
  const Features f = Compute(cam, depth, p);
  const SeedResult r = PlaneSeeds(cam, f, p);
  ASSERT_EQ(r.objects, 1);
  EXPECT_EQ(r.seeds.at<std::uint16_t>(110, 155), 1);              // the object's middle
  EXPECT_EQ(r.seeds.at<std::uint16_t>(20, 20), kBackgroundSeed);  // the table far away
  // Every seed pixel lies on the object.
  cv::Mat on_object(depth.size(), CV_8U, cv::Scalar(0));
  on_object(box).setTo(255);
  EXPECT_EQ(cv::countNonZero((r.seeds == 1) & (on_object == 0)), 0);
  ASSERT_EQ(r.planes_camera.size(), 1u);
  EXPECT_NEAR(r.planes_camera[0][3], 0.8, 0.005);  // the table, 0.8 m from the camera
}

TEST(DetectSeedsOnPlane, GivesNoSeedOnAFlatTable) {
  const PinholeCamera cam = SmallCamera();
  const cv::Mat depth = TableDepth(
      cam, [](int, int) { return 0.0; }, 2);
  const SegmentParams p;
  const SeedResult r = PlaneSeeds(cam, Compute(cam, depth, p), p);
  EXPECT_EQ(r.objects, 0);
  EXPECT_EQ(cv::countNonZero(r.seeds == kBackgroundSeed), depth.rows * depth.cols);
}

TEST(DetectSeedsOnPlane, GivesTwoSeedsToTwoTouchingObjects) {
  const PinholeCamera cam = SmallCamera();
  const cv::Rect a(90, 80, 60, 60), b(150, 80, 60, 60);  // sharing the edge x = 150
  const cv::Mat depth = TableDepth(
      cam,
      [&](int x, int y) {
        if (a.contains({x, y})) return 0.04;
        if (b.contains({x, y})) return 0.09;
        return 0.0;
      },
      3);
  const SegmentParams p;
  const SeedResult r = PlaneSeeds(cam, Compute(cam, depth, p), p);
  ASSERT_EQ(r.objects, 2);
  const std::uint16_t ia = r.seeds.at<std::uint16_t>(110, 120);
  const std::uint16_t ib = r.seeds.at<std::uint16_t>(110, 180);
  EXPECT_GE(ia, 1);
  EXPECT_GE(ib, 1);
  EXPECT_NE(ia, ib);
  EXPECT_NE(ia, kBackgroundSeed);
  EXPECT_NE(ib, kBackgroundSeed);
}

TEST(DetectSeedsOnPlane, FillsAHoleThatBoundarySpecksCutInsideASeed) {
  // A 6 cm box with a 2 cm deep dimple in its top: the dimple's step is a closed depth-edge ring
  // inside the box that separates nothing; the dimple stays above the table, so it is the box's.
  const PinholeCamera cam = SmallCamera();
  const cv::Rect box(120, 80, 70, 70), dimple(148, 108, 14, 14);  // box smaller than a support
  const cv::Mat depth = TableDepth(
      cam,
      [&](int x, int y) {
        if (dimple.contains({x, y})) return 0.04;
        if (box.contains({x, y})) return 0.06;
        return 0.0;
      },
      6);
  const SegmentParams p;
  const Features f = Compute(cam, depth, p);
  const SeedResult r = PlaneSeeds(cam, f, p);
  ASSERT_EQ(r.objects, 1);
  // The ring is in the boundary map, yet the dimple's centre and its rim belong to the seed.
  EXPECT_GT(cv::countNonZero(r.boundary(dimple)), 20);
  EXPECT_EQ(r.seeds.at<std::uint16_t>(115, 155), 1);
  EXPECT_EQ(r.seeds.at<std::uint16_t>(108, 155), 1);
  EXPECT_EQ(cv::countNonZero(r.seeds(dimple) == 0), 0);
}

// A cup: an 8 cm square wall whose inside slopes down over 12 px to a well whose floor (or, for
// an apple in a bowl, a block) stands `inner_m` above the table. The floor meets the slope at a
// concave crease all round, so no rule of the merge joins the two by their facing zone.
cv::Mat CupDepth(const PinholeCamera& cam, double inner_m, std::uint32_t seed) {
  const cv::Rect cup(115, 75, 80, 80), well(140, 100, 30, 30);  // cup smaller than a support
  return TableDepth(
      cam,
      [&](int x, int y) {
        if (well.contains({x, y})) return inner_m;
        if (!cup.contains({x, y})) return 0.0;
        const int dx = std::max({well.x - x, x - (well.br().x - 1), 0});
        const int dy = std::max({well.y - y, y - (well.br().y - 1), 0});
        const double t = std::min(1.0, std::hypot(dx, dy) / 12.0);
        return inner_m < 0.08 ? 0.015 + t * (0.08 - 0.015) : 0.08;
      },
      seed);
}

TEST(DetectSeedsOnPlane, JoinsAFloorSeenThroughAnOpeningToItsObject) {
  // The well's floor, 1.5 cm high, is enclosed by the wall and lower than it: the cup's inside.
  // Seen from above it is a flat top walled in by the higher wall, which the plateau split
  // (SplitsASeedHoldingTwoFlatTopsOfDifferentHeights) leaves whole.
  const PinholeCamera cam = SmallCamera();
  const SegmentParams p;
  const SeedResult r = PlaneSeeds(cam, Compute(cam, CupDepth(cam, 0.015, 7), p), p);
  ASSERT_EQ(r.objects, 1);
  EXPECT_EQ(r.seeds.at<std::uint16_t>(115, 155), 1);  // the floor
  EXPECT_EQ(r.seeds.at<std::uint16_t>(82, 155), 1);   // the wall
}

TEST(DetectSeedsOnPlane, KeepsAnObjectStandingInsideAnotherApart) {
  // A block 12 cm high inside the 8 cm wall (an apple in a bowl) is enclosed but stands above
  // its surroundings: two seeds.
  const PinholeCamera cam = SmallCamera();
  const SegmentParams p;
  const SeedResult r = PlaneSeeds(cam, Compute(cam, CupDepth(cam, 0.12, 8), p), p);
  ASSERT_EQ(r.objects, 2);
  EXPECT_NE(r.seeds.at<std::uint16_t>(115, 155), r.seeds.at<std::uint16_t>(82, 155));
}

// A 7 cm body with a bar 2 cm nearer the camera inside its outline (a mug's handle in front of
// the mug): the depth step around the bar splits it off; it floats above the table, its ring is
// the body, so it is a part of the body. A box beside a taller one (its ring mostly the table,
// GivesTwoSeedsToTwoTouchingObjects) and a block rising 4 cm above the cup around it
// (KeepsAnObjectStandingInsideAnotherApart) stay apart.
TEST(DetectSeedsOnPlane, JoinsAPartInFrontOfItsBodyToTheBody) {
  const PinholeCamera cam = SmallCamera();
  const cv::Rect body(120, 70, 60, 70), bar(144, 85, 12, 35);
  const cv::Mat depth = TableDepth(
      cam,
      [&](int x, int y) {
        if (bar.contains({x, y})) return 0.09;
        return body.contains({x, y}) ? 0.07 : 0.0;
      },
      7);
  const SegmentParams p;
  const Features f = Compute(cam, depth, p);
  const SeedResult r = PlaneSeeds(cam, f, p);
  ASSERT_EQ(r.objects, 1);
  EXPECT_EQ(r.seeds.at<std::uint16_t>(102, 150), 1);  // the bar's middle
  EXPECT_EQ(r.seeds.at<std::uint16_t>(102, 130), 1);  // the body beside it
  SegmentParams off = p;
  off.plane_merge_float_m = 0;
  EXPECT_EQ(PlaneSeeds(cam, f, off).objects, 2);
}

// A flat 12 mm object whose sides rise linearly over 30 px (a rock in sand): its outer 10 px are
// below the 4 mm candidate margin, so the background gap (5 px), measured from the candidates,
// makes the outer 5 px hard background. Measured from the pixels above 2 mm connected to the
// candidates, the rim stays free (but for the corners, where the rim is narrower).
TEST(DetectSeedsOnPlane, KeepsTheLowRimOfAFlatObjectFreeWhenTheGapStartsAtItsLowPixels) {
  const PinholeCamera cam = SmallCamera();
  const cv::Rect rock(115, 80, 90, 80);
  const cv::Mat depth = TableDepth(
      cam,
      [&](int x, int y) {
        if (!rock.contains({x, y})) return 0.0;
        const int inside =
            std::min({x - rock.x, rock.br().x - 1 - x, y - rock.y, rock.br().y - 1 - y});
        return 0.012 * std::min(1.0, inside / 30.0);
      },
      9);
  SegmentParams p;
  const Features f = Compute(cam, depth, p);
  const cv::Rect rim_inside(rock.x + 2, rock.y + 2, rock.width - 4, rock.height - 4);
  const SeedResult off = PlaneSeeds(cam, f, p);
  ASSERT_EQ(off.objects, 1);
  const int hard_off = cv::countNonZero(off.seeds(rim_inside) == kBackgroundSeed);
  EXPECT_GT(hard_off, 500);
  p.plane_background_low_height_m = 0.002;
  p.plane_background_low_reach_px = 8;
  const SeedResult on = PlaneSeeds(cam, f, p);
  ASSERT_EQ(on.objects, 1);
  EXPECT_LT(cv::countNonZero(on.seeds(rim_inside) == kBackgroundSeed), hard_off / 10);
  EXPECT_EQ(on.seeds.at<std::uint16_t>(20, 20), kBackgroundSeed);  // the table far away
}

// Two boxes pressed together (x 90 .. 155 and 155 .. 220), `low_m` and `high_m` high, the higher
// one's top rising smoothly over `rise_px` inside its outline (no depth step, only weak creases:
// one seed without the split), the outer sides ramping into the table over 15 px. Seen from above,
// the seed holds two flat tops.
cv::Mat TwoTopsDepth(const PinholeCamera& cam, double low_m, double high_m, double rise_px,
                     std::uint32_t seed) {
  const cv::Rect both(90, 80, 130, 70), high(155, 80, 65, 70);
  return TableDepth(
      cam,
      [&](int x, int y) {
        return low_m * Ramp(x, y, both, 15.0) +
               (high_m - low_m) * Ramp(x, y, high, rise_px) * Ramp(x, y, both, 15.0);
      },
      seed);
}

TEST(DetectSeedsOnPlane, SplitsASeedHoldingTwoFlatTopsOfDifferentHeights) {
  const PinholeCamera cam = SmallCamera();
  const cv::Mat depth = TwoTopsDepth(cam, 0.04, 0.08, 30.0, 10);
  SegmentParams p;
  const Features f = Compute(cam, depth, p);
  SegmentParams off = p;
  off.plane_plateau_cell_m = 0;
  ASSERT_EQ(PlaneSeeds(cam, f, off).objects, 1);  // the creases do not cut the seed
  const SeedResult r = PlaneSeeds(cam, f, p);
  ASSERT_EQ(r.objects, 2);
  const std::uint16_t low = r.seeds.at<std::uint16_t>(115, 120);
  const std::uint16_t high = r.seeds.at<std::uint16_t>(115, 190);
  EXPECT_TRUE(low == 1 || low == 2);
  EXPECT_TRUE(high == 1 || high == 2);
  EXPECT_NE(low, high);
  // Each new seed stays on its own side of the rise (x 155 .. 185).
  EXPECT_EQ(cv::countNonZero(r.seeds(cv::Rect(0, 0, 155, 240)) == high), 0);
  EXPECT_EQ(cv::countNonZero(r.seeds(cv::Rect(185, 0, 135, 240)) == low), 0);
  EXPECT_GT(cv::countNonZero(r.seeds == high), 1000);
  EXPECT_GT(cv::countNonZero(r.seeds == low), 2000);
}

TEST(DetectSeedsOnPlane, KeepsTwoTopsLessThanTheMinimumStepApartInOneSeed) {
  // Tops 4 and 4.6 cm high, the rise over 4 px: one object with a slightly higher half.
  const PinholeCamera cam = SmallCamera();
  const cv::Mat depth = TwoTopsDepth(cam, 0.04, 0.046, 4.0, 11);
  const SegmentParams p;
  EXPECT_EQ(PlaneSeeds(cam, Compute(cam, depth, p), p).objects, 1);
}

TEST(DetectSeedsOnPlane, DropsSpecksSmallerThanTheMinimumSeed) {
  const PinholeCamera cam = SmallCamera();
  const cv::Rect speck(150, 100, 6, 6);  // 36 px, 2 cm high
  const cv::Mat depth = TableDepth(
      cam,
      [&](int x, int y) {
        return speck.contains({x, y}) ? 0.02 : 0.0;
      },
      4);
  const SegmentParams p;
  EXPECT_EQ(PlaneSeeds(cam, Compute(cam, depth, p), p).objects, 0);
}

// A confident 4 cm box and, beside it, a patch of the same height whose depth confidence is low
// (speckled depth standing off the table, as at a far table edge).
struct ConfidenceScene {
  cv::Rect object{70, 80, 60, 60}, patch{190, 80, 60, 60};
  cv::Mat depth, confidence;
};

ConfidenceScene TwoRaisedRegions(const PinholeCamera& cam) {
  ConfidenceScene s;
  s.depth = TableDepth(
      cam,
      [&](int x, int y) {
        return s.object.contains({x, y}) || s.patch.contains({x, y}) ? 0.04 : 0.0;
      },
      5);
  s.confidence = cv::Mat(cam.size(), CV_32F, cv::Scalar(1.0f));
  s.confidence(s.patch).setTo(0.4f);
  return s;
}

TEST(DetectSeedsOnPlane, SeedsTheConfidentObjectButNotTheUnconfidentPatch) {
  const PinholeCamera cam = SmallCamera();
  const ConfidenceScene s = TwoRaisedRegions(cam);
  const SegmentParams p;
  const Features f = Compute(cam, s.depth, p);
  const SeedResult r =
      DetectSeedsOnPlane(f.depth, cam, f.gradient, f.curvature, f.valid, p, s.confidence);
  ASSERT_EQ(r.objects, 1);
  EXPECT_EQ(r.seeds.at<std::uint16_t>(110, 100), 1);  // the object's middle
  const cv::Mat patch_seeds = r.seeds(s.patch);
  EXPECT_EQ(cv::countNonZero((patch_seeds != 0) & (patch_seeds != kBackgroundSeed)), 0);
  // Off: both raised regions seed.
  SegmentParams off = p;
  off.seed_min_confidence = 0;
  EXPECT_EQ(
      DetectSeedsOnPlane(f.depth, cam, f.gradient, f.curvature, f.valid, off, s.confidence).objects,
      2);
}

TEST(DetectSeedsOnPlane, TreatsAnEmptyConfidenceAsFullyConfident) {
  const PinholeCamera cam = SmallCamera();
  const ConfidenceScene s = TwoRaisedRegions(cam);
  const SegmentParams p;
  const Features f = Compute(cam, s.depth, p);
  const SeedResult none = PlaneSeeds(cam, f, p);
  const SeedResult ones = DetectSeedsOnPlane(f.depth, cam, f.gradient, f.curvature, f.valid, p,
                                             cv::Mat(cam.size(), CV_32F, cv::Scalar(1.0f)));
  EXPECT_EQ(none.objects, 2);
  EXPECT_EQ(cv::countNonZero(none.seeds != ones.seeds), 0);
}

TEST(DetectSeedsOnPlane, RefusesAConfidenceOfTheWrongSizeOrType) {
  const PinholeCamera cam = SmallCamera();
  const ConfidenceScene s = TwoRaisedRegions(cam);
  const SegmentParams p;
  const Features f = Compute(cam, s.depth, p);
  for (const cv::Mat& bad :
       {cv::Mat(10, 10, CV_32F, cv::Scalar(1.0f)), cv::Mat(cam.size(), CV_8U, cv::Scalar(255))}) {
    try {
      DetectSeedsOnPlane(f.depth, cam, f.gradient, f.curvature, f.valid, p, bad);
      ADD_FAILURE() << "no exception";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("confidence"), std::string::npos) << e.what();
    }
  }
}

TEST(SegmentParams, ValidatesTheSeedMethodAndPlaneOptions) {
  SegmentParams p;
  std::string e;
  EXPECT_TRUE(SetSegmentParam(&p, "seed_method", 0, &e)) << e;
  EXPECT_EQ(p.seed_method, SeedMethod::kContours);
  EXPECT_FALSE(SetSegmentParam(&p, "seed_method", 2, &e));
  SegmentParams q;
  q.plane_inlier_m = 0;
  EXPECT_FALSE(q.IsValid(&e));
  EXPECT_NE(e.find("plane_inlier_m"), std::string::npos);
  q = SegmentParams{};
  q.plane_max_height_m = 0.001;
  EXPECT_FALSE(q.IsValid(&e));
  q = SegmentParams{};
  q.plane_max_planes = 0;
  EXPECT_FALSE(q.IsValid(&e));
  q = SegmentParams{};
  q.seed_min_confidence = 1.5;
  EXPECT_FALSE(q.IsValid(&e));
  EXPECT_NE(e.find("seed_min_confidence"), std::string::npos);
  EXPECT_TRUE(SetSegmentParam(&q, "seed_min_confidence", 0.5, &e)) << e;
  EXPECT_EQ(q.seed_min_confidence, 0.5);
  q = SegmentParams{};
  q.plane_merge_rim_max_edge_fraction = 1.5;
  EXPECT_FALSE(q.IsValid(&e));
  EXPECT_NE(e.find("plane_merge_rim_max_edge_fraction"), std::string::npos);
  EXPECT_TRUE(SetSegmentParam(&q, "plane_merge_rim_max_edge_fraction", 0.5, &e)) << e;
  EXPECT_TRUE(SetSegmentParam(&q, "pairwise_curvature", 1, &e)) << e;
  EXPECT_TRUE(q.pairwise_curvature);
  EXPECT_TRUE(q.IsValid(&e)) << e;
  // The merge's bends: any finite curvature, set by key like the others.
  q = SegmentParams{};
  q.plane_merge_min_bend = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(q.IsValid(&e));
  EXPECT_NE(e.find("bends finite"), std::string::npos);
  q = SegmentParams{};
  q.plane_merge_rim_min_bend = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(q.IsValid(&e));
  EXPECT_TRUE(SetSegmentParam(&q, "plane_merge_rim_min_bend", 0.02, &e)) << e;
  EXPECT_TRUE(SetSegmentParam(&q, "plane_merge_min_bend", -0.001, &e)) << e;
  EXPECT_EQ(q.plane_merge_min_bend, -0.001);
  EXPECT_TRUE(q.IsValid(&e)) << e;
}

}  // namespace
}  // namespace armeye
