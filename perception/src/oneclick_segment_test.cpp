#include "armeye/perception/segment_oneclick.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "oneclick_internal.hpp"
#include "oneclick_models.hpp"

namespace armeye {
namespace {

// A distortion-free w x h camera of focal length f (px) with the principal point at the centre.
PinholeCamera CentredCamera(int w, int h, double f) {
  PinholeCamera c;
  c.width = w;
  c.height = h;
  c.fx = c.fy = f;
  c.cx = w / 2.0 - 0.5;
  c.cy = h / 2.0 - 0.5;
  return c;
}

struct Scene {
  SegmentInput in;
  cv::Mat truth;  // CV_8U 255 = the box
};

// A camera 0.8 m above a textured table looking straight down at one coloured box (5 cm high).
// With `featureless`, no box: a uniform, untextured table (nothing to segment).
Scene TableWithBox(bool featureless, std::uint32_t seed) {
  Scene s;
  const int w = 240, h = 180;
  s.in.camera = CentredCamera(w, h, 300);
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

TEST(SegmentAtPixel, LeavesTheCallersDepthUntouchedSoEveryMethodSeesTheSameInput) {
  // The chapter-3 features once wrote the median-smoothed depth into the caller's buffer: a
  // second click (or method) on the same input then saw other depth and cut another mask.
  const Scene s = TableWithBox(false, 2);
  const cv::Mat depth_before = s.in.depth_m.clone(), image_before = s.in.image.clone();
  for (OneClickMethod m :
       {OneClickMethod::kChapter4, OneClickMethod::kChapter3, OneClickMethod::kBk2010}) {
    OneClickOptions o;
    o.method = m;  // default median: the case that wrote through
    const OneClickResult first = SegmentAtPixel(s.in, 120, 85, o);
    const cv::Mat same_depth = (s.in.depth_m == depth_before) | (s.in.depth_m != s.in.depth_m);
    EXPECT_EQ(cv::countNonZero(same_depth), static_cast<int>(same_depth.total()))
        << OneClickMethodName(m);
    EXPECT_EQ(cv::norm(s.in.image, image_before, cv::NORM_INF), 0.0) << OneClickMethodName(m);
    const OneClickResult again = SegmentAtPixel(s.in, 120, 85, o);
    EXPECT_EQ(cv::countNonZero(first.mask != again.mask), 0) << OneClickMethodName(m);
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

TEST(SegmentAtPixel, SeedsAClickOnADepthHoleAtTheNearestPixelWithDepth) {
  Scene s = TableWithBox(false, 1);
  s.in.depth_m(cv::Rect(114, 79, 13, 13)).setTo(std::numeric_limits<float>::quiet_NaN());
  OneClickOptions o;
  o.depth_median_ksize = 1;
  const OneClickResult r = SegmentAtPixel(s.in, 120, 85, o);
  EXPECT_EQ(r.seed_px, cv::Point(120, 85));
  EXPECT_NEAR(cv::norm(r.seed_depth_px - r.seed_px), 7.0, 1.0);
  EXPECT_NE(r.message.find("nearest pixel with depth"), std::string::npos);
  EXPECT_NEAR(r.seed_point_base_m.z(), 0.75, 0.03);  // on the box, not the table
  o.seed_search_px = 5;
  EXPECT_THROW(SegmentAtPixel(s.in, 120, 85, o), std::invalid_argument);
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

TEST(SegmentAtPixel, TakesTheDepthConfidenceIntoItsWindowAndRejectsAWrongOne) {
  Scene s = TableWithBox(false, 1);
  OneClickOptions o;
  o.depth_median_ksize = 1;
  for (OneClickMethod m :
       {OneClickMethod::kChapter4, OneClickMethod::kChapter3, OneClickMethod::kBk2010}) {
    o.method = m;
    s.in.confidence = cv::Mat();
    const cv::Mat without = SegmentAtPixel(s.in, 120, 85, o).mask;
    s.in.confidence = cv::Mat(s.in.depth_m.size(), CV_32F, cv::Scalar(1.0f));  // fully confident
    EXPECT_EQ(cv::countNonZero(SegmentAtPixel(s.in, 120, 85, o).mask != without), 0)
        << OneClickMethodName(m);
  }
  // Chapter 3 reads it: depth this unsure seeds no object there, so the one-click seeds cut.
  o.method = OneClickMethod::kChapter3;
  s.in.confidence.setTo(0.5f);
  const OneClickResult r = SegmentAtPixel(s.in, 120, 85, o);
  ASSERT_FALSE(r.history.empty());
  EXPECT_NE(r.history.front().event.find("no chapter-3 object"), std::string::npos);
  s.in.confidence = cv::Mat(10, 10, CV_32F, cv::Scalar(1.0f));
  try {
    SegmentAtPixel(s.in, 120, 85, o);
    ADD_FAILURE() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("confidence"), std::string::npos);
  }
}

// The test camera's pose with the base frame's z up: the table (0.8 m below the camera) at base
// z = 0.
Eigen::Isometry3d CameraLookingDown() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0, 0, 0.8);
  return T;
}

// Paints `r` with the table's own pattern at depth z_m (an object that looks like its support).
void PaintLikeTheTable(Scene* s, const cv::Rect& r, float z_m) {
  s->in.depth_m(r).setTo(z_m);
  for (int y = r.y; y < r.br().y; ++y) {
    for (int x = r.x; x < r.br().x; ++x) {
      const float g = 120 + 25 * std::sin(x * 0.15f + 3 * std::sin(y * 0.05f));
      s->in.image.at<cv::Vec3b>(y, x) =
          cv::Vec3b(cv::saturate_cast<uchar>(g * 0.6f), cv::saturate_cast<uchar>(g * 0.8f),
                    cv::saturate_cast<uchar>(g));
    }
  }
}

TEST(SegmentAtPixel, KeepsTheSupportingPlaneOutOfAnObjectThatLooksLikeIt) {
  Scene s = TableWithBox(false, 4);
  s.in.T_base_camera = CameraLookingDown();
  // A 6 x 6 x 5 cm box painted like the table: only the 5 cm step tells them apart (the
  // scene's red box is made table again first).
  const cv::Rect box(108, 73, 24, 24);
  PaintLikeTheTable(&s, cv::Rect(90, 60, 60, 50), 0.8f);
  PaintLikeTheTable(&s, box, 0.75f);
  s.truth.setTo(0);
  s.truth(box).setTo(255);
  OneClickOptions o;
  o.depth_median_ksize = 1;
  ASSERT_EQ(o.support_inlier_m, 0.004);  // the default
  o.ellipsoid_support_feet = 1;
  const OneClickResult r = SegmentAtPixel(s.in, 120, 85, o);
  EXPECT_GT(F1(s.truth, r.mask), 0.9);
  EXPECT_EQ(cv::countNonZero(r.mask & (s.in.depth_m > 0.79f)), 0);  // no table pixel
  // The table, base z = 0, normal up, reported in the result and the message.
  EXPECT_NEAR(r.support_plane_base[2], 1.0, 1e-3);
  EXPECT_NEAR(r.support_plane_base[3], 0.0, 2e-3);
  EXPECT_NE(r.message.find("supporting plane"), std::string::npos);
  // Only the top is seen from above; its feet on the table give the ellipsoid the box's height.
  ASSERT_TRUE(r.ellipsoid.valid);
  EXPECT_GT(r.ellipsoid.center_m.z(), 0.76);
  EXPECT_LT(r.ellipsoid.center_m.z(), 0.79);
  // support_inlier_m = 0: the thesis' method, no plane.
  o.support_inlier_m = 0;
  EXPECT_EQ(SegmentAtPixel(s.in, 120, 85, o).support_plane_base.squaredNorm(), 0.0);
}

TEST(SegmentAtPixel, NeverTakesTheClickedSurfaceOrAPlaneAboveTheSeedForTheSupport) {
  Scene s = TableWithBox(false, 5);
  s.in.T_base_camera = CameraLookingDown();
  OneClickOptions o;
  o.depth_median_ksize = 1;
  o.support_inlier_m = 0.004;
  // A click on the table: the table holds the seed and the box top is above it.
  const OneClickResult table = SegmentAtPixel(s.in, 30, 150, o);
  EXPECT_EQ(table.support_plane_base.squaredNorm(), 0.0);
  // Base z pointing down (the identity pose here): no plane has the seed above it.
  s.in.T_base_camera = Eigen::Isometry3d::Identity();
  EXPECT_EQ(SegmentAtPixel(s.in, 120, 85, o).support_plane_base.squaredNorm(), 0.0);
}

// A pen (a capsule of 5 mm radius, 13 cm long) lying on the test table, 1 mm per pixel: the
// object seed's sphere (2.5 cm) around its top holds a disk of the table.
// An empty 320 x 240 view of the test table 0.8 m below the camera (1 mm per pixel), nothing
// painted yet.
Scene TableLookingDown() {
  Scene s;
  const int w = 320, h = 240;
  s.in.camera = CentredCamera(w, h, 800);
  s.in.T_base_camera = CameraLookingDown();
  s.in.image = cv::Mat(h, w, CV_8UC3);
  s.in.depth_m = cv::Mat(h, w, CV_32F, cv::Scalar(0.8f));
  s.truth = cv::Mat(h, w, CV_8U, cv::Scalar(0));
  return s;
}

// The table's pattern at (x, y), its channels scaled by `tint`, with sensor noise.
cv::Vec3b NoisyTableColour(int x, int y, const cv::Vec3f& tint, std::mt19937& rng,
                           std::normal_distribution<float>& noise) {
  const float g = 120 + 25 * std::sin(x * 0.15f + 3 * std::sin(y * 0.05f));
  const uchar b = cv::saturate_cast<uchar>(g * tint[0] + noise(rng));
  const uchar gr = cv::saturate_cast<uchar>(g * tint[1] + noise(rng));
  return cv::Vec3b(b, gr, cv::saturate_cast<uchar>(g * tint[2] + noise(rng)));
}

Scene PenOnTheTable() {
  Scene s = TableLookingDown();
  const int w = s.in.image.cols, h = s.in.image.rows;
  std::mt19937 rng(11);
  std::normal_distribution<float> noise(0.0f, 3.0f);
  const double r_m = 0.005, px_m = 0.8 / 800;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      cv::Vec3b c = NoisyTableColour(x, y, cv::Vec3f(0.6f, 0.8f, 1.0f), rng, noise);
      const double dy_m = (y - h / 2.0 + 0.5) * px_m;
      if (std::abs(x - w / 2.0) < 65 && std::abs(dy_m) < r_m) {
        // Depth of the cylinder's surface (the camera is 0.8 m above the table, the axis 5 mm).
        s.in.depth_m.at<float>(y, x) =
            static_cast<float>(0.8 - r_m - std::sqrt(r_m * r_m - dy_m * dy_m));
        s.truth.at<std::uint8_t>(y, x) = 255;
        c = cv::Vec3b(cv::saturate_cast<uchar>(60 + noise(rng)),
                      cv::saturate_cast<uchar>(150 + noise(rng)),
                      cv::saturate_cast<uchar>(50 + noise(rng)));
      }
      s.in.image.at<cv::Vec3b>(y, x) = c;
    }
  }
  return s;
}

TEST(SegmentAtPixel, ClipsTheTableOutOfTheObjectSeedOfAFlatObject) {
  const Scene s = PenOnTheTable();
  OneClickOptions o;
  o.depth_median_ksize = 1;
  o.support_lo_ransac = 1;
  o.support_seed_clip_share = 0.5;
  const OneClickResult clipped = SegmentAtPixel(s.in, 160, 120, o);
  ASSERT_GT(clipped.support_plane_base.squaredNorm(), 0.0);
  EXPECT_GT(F1(s.truth, clipped.mask), 0.8);
  // The whole seed: the models learn its table disk as the object, and the region keeps some.
  o.support_seed_clip_share = 0;
  const OneClickResult whole = SegmentAtPixel(s.in, 160, 120, o);
  EXPECT_GT(cv::countNonZero(whole.mask & ~s.truth), cv::countNonZero(clipped.mask & ~s.truth));
}

TEST(SeedSphereSupport, MarksTheSupportInTheSeedSphereOnlyBeyondTheGapFromTheClippedSeed) {
  // A 1 mm per pixel view of a table 1 m away (camera frame, the plane z = 1 with the camera on
  // its positive side) and a 1 cm high strip on it (the clipped seed, rows 45-54); the object
  // seed's sphere is the disk of 30 px round (50, 50).
  oneclick_detail::Window w;
  w.input.camera = CentredCamera(100, 100, 1000);
  w.seed_camera_m = Eigen::Vector3d(0, 0, 0.99);
  w.points_camera = cv::Mat(100, 100, CV_32FC3);
  w.object_seed = cv::Mat(100, 100, CV_8U, cv::Scalar(0));
  cv::circle(w.object_seed, cv::Point(50, 50), 30, cv::Scalar(255), -1);
  cv::Mat kept(100, 100, CV_8U, cv::Scalar(0));
  kept(cv::Rect(0, 45, 100, 10)).setTo(255);
  kept &= w.object_seed;
  for (int y = 0; y < 100; ++y) {
    for (int x = 0; x < 100; ++x) {
      const float z = kept.at<std::uint8_t>(y, x) ? 0.99f : 1.0f;
      w.points_camera.at<cv::Vec3f>(y, x) =
          cv::Vec3f((x - 49.5f) * z / 1000, (y - 49.5f) * z / 1000, z);
    }
  }
  oneclick_detail::Plane table;
  table.n = Eigen::Vector3d(0, 0, -1);
  table.d = 1;
  table.valid = true;
  // gap 6 mm = 6 px at the seed's depth
  const cv::Mat m = oneclick_detail::SeedSphereSupport(w, kept, table, 0.004, 0.006);
  EXPECT_EQ(m.at<std::uint8_t>(50, 50), 0);    // the clipped seed
  EXPECT_EQ(m.at<std::uint8_t>(40, 50), 0);    // table 5 px from it: free (a rock's low rim)
  EXPECT_EQ(m.at<std::uint8_t>(30, 50), 255);  // table 15 px from it, in the sphere
  EXPECT_EQ(m.at<std::uint8_t>(5, 50), 0);     // table outside the sphere: SupportMask's part
  EXPECT_EQ(cv::countNonZero(m & ~w.object_seed), 0);
  EXPECT_EQ(cv::countNonZero(oneclick_detail::SeedSphereSupport(w, kept, table, 0.004, 0.03)), 0);
}

// A card (9 x 6 cm, 3 mm thick) painted like the test table lying on it, 1 mm per pixel: its top
// lies inside the support's 4 mm band, and only its height tells it from the table.
Scene CardOnTheTable() {
  Scene s = TableLookingDown();
  const cv::Rect card(115, 90, 90, 60);
  s.truth(card).setTo(255);
  s.in.depth_m(card).setTo(0.797f);
  std::mt19937 rng(12);
  std::normal_distribution<float> noise(0.0f, 3.0f);
  for (int y = 0; y < s.in.image.rows; ++y) {
    for (int x = 0; x < s.in.image.cols; ++x) {
      s.in.image.at<cv::Vec3b>(y, x) =
          NoisyTableColour(x, y, cv::Vec3f(0.9f, 0.95f, 1.0f), rng, noise);
    }
  }
  return s;
}

TEST(SegmentAtPixel, NarrowsTheSupportBandUnderACardLowerThanTheBand) {
  const Scene s = CardOnTheTable();
  OneClickOptions o;
  o.depth_median_ksize = 1;
  // The 4 mm band alone: the table (the seed 3 mm above it) is no support.
  o.support_min_band_m = 0;
  EXPECT_EQ(SegmentAtPixel(s.in, 160, 120, o).support_plane_base.squaredNorm(), 0.0);
  // The band of this click: half the seed's height, 1.5 mm. The table is the support, its band
  // is kept out and the card above it is free to join.
  o.support_min_band_m = 0.001;
  const OneClickResult r = SegmentAtPixel(s.in, 160, 120, o);
  EXPECT_NEAR(r.support_plane_base[2], 1.0, 1e-3);
  EXPECT_NEAR(r.support_plane_base[3], 0.0, 5e-4);
  EXPECT_GT(F1(s.truth, r.mask), 0.95);
  EXPECT_EQ(cv::countNonZero(r.mask & ~s.truth), 0);
  // A band below support_min_band_m is refused: the table is no support for a 3 mm seed height.
  o.support_min_band_m = 0.002;
  const OneClickResult strict = SegmentAtPixel(s.in, 160, 120, o);
  EXPECT_FALSE(strict.support_plane_base[2] > 0.999 &&
               std::abs(strict.support_plane_base[3]) < 5e-4);
}

TEST(SegmentAtPixel, GivesChapterFourItsOwnObjectSeedRadiusAndLeavesTheBaselinesTheShared) {
  const Scene s = TableWithBox(false, 5);
  OneClickOptions o;
  o.support_inlier_m = 0;  // no plane: the seed sphere alone decides what the seed holds
  o.max_iterations = 1;
  o.ch4_object_seed_radius_m = 0;  // every method on the shared radius
  o.depth_step_m = 0;              // the box's 5 cm edge would stop the cut at the top either way
  OneClickOptions wide = o;
  wide.object_seed_radius_m = 0.1;  // reaches the table round the box (5 cm below its top)
  OneClickOptions own = o;
  own.ch4_object_seed_radius_m = 0.1;
  // Chapter 4 takes its own radius: the same cut as with the shared radius at that value, and
  // not the cut of the shared default.
  const cv::Mat ch4_own = SegmentAtPixel(s.in, 120, 85, own).mask;
  EXPECT_EQ(cv::countNonZero(ch4_own != SegmentAtPixel(s.in, 120, 85, wide).mask), 0);
  EXPECT_GT(cv::countNonZero(ch4_own != SegmentAtPixel(s.in, 120, 85, o).mask), 0);
  // Bjorkman-Kragic keeps the shared radius.
  o.method = own.method = wide.method = OneClickMethod::kBk2010;
  const cv::Mat bk_own = SegmentAtPixel(s.in, 120, 85, own).mask;
  EXPECT_EQ(cv::countNonZero(bk_own != SegmentAtPixel(s.in, 120, 85, o).mask), 0);
  EXPECT_GT(cv::countNonZero(bk_own != SegmentAtPixel(s.in, 120, 85, wide).mask), 0);
  own.ch4_object_seed_radius_m = 0.13;  // beyond the background ring's inner sphere
  EXPECT_FALSE(own.IsValid(nullptr));
}

// TableWithBox(false, seed) seen from above, with two boxes side by side painted like each other
// and like the table around them (the 60 x 50 px patch at (90, 60)); the truth is the clicked one.
Scene TwoBoxesPaintedAlike(std::uint32_t seed, const cv::Rect& clicked, const cv::Rect& neighbour,
                           float clicked_grey, float neighbour_grey) {
  Scene s = TableWithBox(false, seed);
  s.in.T_base_camera = CameraLookingDown();
  PaintLikeTheTable(&s, cv::Rect(90, 60, 60, 50), 0.8f);
  PaintLikeTheTable(&s, clicked, clicked_grey);
  PaintLikeTheTable(&s, neighbour, neighbour_grey);
  s.truth.setTo(0);
  s.truth(clicked).setTo(255);
  return s;
}

TEST(SegmentAtPixel, StopsAtTheDepthStepToATouchingObjectThatLooksTheSame) {
  // Two boxes painted like each other (and the table), side by side in the image: the clicked
  // one 5 cm high, its neighbour 8 cm high, so their shared edge is a 3 cm depth step.
  const cv::Rect clicked(100, 65, 40, 40), neighbour(140, 65, 24, 40);
  const Scene s = TwoBoxesPaintedAlike(6, clicked, neighbour, 0.75f, 0.72f);
  OneClickOptions o;
  o.depth_median_ksize = 1;
  o.nu = 0.3;  // a flat metric: the n-links barely see the depth feature, the neighbour joins
  o.other_seed_min_share = 0;  // the neighbour's own plane seed would keep it out (test below)
  o.depth_step_m = 0;
  const cv::Mat off = SegmentAtPixel(s.in, 120, 85, o).mask;
  o.depth_step_m = 0.02;
  const cv::Mat on = SegmentAtPixel(s.in, 120, 85, o).mask;
  const int leak_off = cv::countNonZero(off(neighbour)), leak_on = cv::countNonZero(on(neighbour));
  EXPECT_GT(leak_off, neighbour.area() / 2);
  EXPECT_LT(leak_on, neighbour.area() / 10);
  EXPECT_GT(F1(s.truth, on), 0.9);
}

TEST(SegmentAtPixel, KeepsATouchingObjectWithItsOwnChapterThreeSeedOutOfTheRegion) {
  // The scene of the depth-step test without the depth-step factor: with a flat metric the
  // neighbour joins unless its own plane seed (split from the clicked box's at their depth edge)
  // is hard background.
  const cv::Rect clicked(100, 65, 40, 40), neighbour(140, 65, 24, 40);
  const Scene s = TwoBoxesPaintedAlike(6, clicked, neighbour, 0.75f, 0.72f);
  OneClickOptions o;
  o.depth_median_ksize = 1;
  o.nu = 0.3;
  o.depth_step_m = 0;
  o.other_seed_min_share = 0;
  const cv::Mat off = SegmentAtPixel(s.in, 120, 85, o).mask;
  o.other_seed_min_share = 0.02;
  const OneClickResult on = SegmentAtPixel(s.in, 120, 85, o);
  EXPECT_GT(cv::countNonZero(off(neighbour)), neighbour.area() / 2);
  EXPECT_LT(cv::countNonZero(on.mask(neighbour)), neighbour.area() / 10);
  EXPECT_GT(F1(s.truth, on.mask), 0.9);
  bool timed = false;
  for (const auto& [stage, seconds] : on.timings_s) timed |= stage == "other_seeds";
  EXPECT_TRUE(timed);
}

TEST(SegmentAtPixel, LearnsTheClickedObjectsOwnPlaneSeedInTheFirstModels) {
  // A box painted like the table: appearance tells nothing, the first ellipsoid decides. From the
  // seed sphere alone it is fitted to the cap the sphere cuts out of the box's top; from the box's
  // own plane seed, to the whole top.
  Scene s = TableWithBox(false, 7);
  s.in.T_base_camera = CameraLookingDown();
  const cv::Rect box(90, 60, 60, 50);
  PaintLikeTheTable(&s, box, 0.75f);
  OneClickOptions o;
  o.depth_median_ksize = 1;
  o.max_iterations = 1;  // the first models' cut
  o.depth_step_m = 0;    // the box's 5 cm edge would stop any cut at its top
  o.own_seed_first_region = 0;
  const double seed_only = F1(s.truth, SegmentAtPixel(s.in, 105, 75, o).mask);
  o.own_seed_first_region = 1;
  const double with_own = F1(s.truth, SegmentAtPixel(s.in, 105, 75, o).mask);
  EXPECT_GT(with_own, 0.9);
  EXPECT_GT(with_own, seed_only + 0.05) << seed_only;
}

TEST(SegmentAtPixel, CutsTheObjectSeedWhereItReachesIntoALargerNeighboursPlaneSeed) {
  // A narrow box (3 cm high) beside a larger one (4 cm high), both painted like the table: the
  // 2.75 cm seed sphere round a click near the narrow box's edge reaches across the 1 cm step
  // onto the larger box's top, so the larger box's plane seed (8.6 times the clicked box's)
  // holds 6 % of the object seed and, as the clicked object's own, is learned by the first models
  // and joins; with the size rule it is another object's and the object seed stops at it.
  const cv::Rect clicked(96, 70, 16, 40), neighbour(112, 60, 40, 50);
  const Scene s = TwoBoxesPaintedAlike(8, clicked, neighbour, 0.77f, 0.76f);
  OneClickOptions o;
  o.depth_median_ksize = 1;
  o.other_seed_max_size_ratio = 0;
  const cv::Mat off = SegmentAtPixel(s.in, 107, 90, o).mask;
  o.other_seed_max_size_ratio = 3;
  const OneClickResult on = SegmentAtPixel(s.in, 107, 90, o);
  EXPECT_GT(cv::countNonZero(off(neighbour)), neighbour.area() / 2);
  EXPECT_LT(cv::countNonZero(on.mask(neighbour)), neighbour.area() / 20);
  EXPECT_GT(F1(s.truth, on.mask), 0.9);
}

TEST(SegmentAtPixel, TakesTheFarPieceOfABookSplitByTheBoxStandingOnItWhenItLooksLikeTheClickedOne) {
  // A red book (2 cm high) on the textured table with a green box (8 cm high) standing across its
  // middle: in the image the book is two pieces, each with its own plane seed. The far piece's
  // seed does not reach into the seed sphere, so it is another object's and hard background;
  // its colour and texture are the clicked piece's and unlike the table's, so with the rule it
  // is the clicked object's, free, in the first region and kept although it does not touch it.
  Scene s = TableWithBox(false, 10);
  s.in.T_base_camera = CameraLookingDown();
  PaintLikeTheTable(&s, cv::Rect(90, 60, 60, 50), 0.8f);
  const cv::Rect book(62, 70, 56, 36), box(88, 62, 12, 52);
  const cv::Rect near_piece(book.x, book.y, box.x - book.x, book.height),
      far_piece(box.br().x, book.y, book.br().x - box.br().x, book.height);
  std::mt19937 rng(10);
  std::normal_distribution<float> noise(0.0f, 3.0f);
  auto paint = [&](const cv::Rect& r, float z_m, cv::Vec3b c) {
    s.in.depth_m(r).setTo(z_m);
    for (int y = r.y; y < r.br().y; ++y) {
      for (int x = r.x; x < r.br().x; ++x) {
        cv::Vec3b v = c;
        for (int k = 0; k < 3; ++k) v[k] = cv::saturate_cast<uchar>(v[k] + noise(rng));
        s.in.image.at<cv::Vec3b>(y, x) = v;
      }
    }
  };
  paint(book, 0.78f, cv::Vec3b(40, 50, 190));
  paint(box, 0.72f, cv::Vec3b(60, 170, 60));
  s.truth.setTo(0);
  s.truth(near_piece).setTo(255);
  s.truth(far_piece).setTo(255);
  OneClickOptions o;
  o.depth_median_ksize = 1;
  o.other_seed_readmit_llr = 0;
  const cv::Mat off = SegmentAtPixel(s.in, 75, 88, o).mask;
  o.other_seed_readmit_llr = 6.5;
  const cv::Mat on = SegmentAtPixel(s.in, 75, 88, o).mask;
  EXPECT_LT(cv::countNonZero(off(far_piece)), far_piece.area() / 10);
  EXPECT_GT(cv::countNonZero(on(far_piece)), far_piece.area() * 9 / 10);
  EXPECT_LT(cv::countNonZero(on(box)), box.area() / 20);
  EXPECT_GT(F1(s.truth, on), 0.9);
}

TEST(SegmentAtPixel, TakesTheRaisedPlatformAsTheSupportWhenNoPlaneReachesTheRing) {
  // A 6 cm platform (16 x 16 cm) on a bumpy table (blocks of random height, like gravel), and on
  // it a 4 x 4 x 1.2 cm box, everything painted like the table. Round the box's top the
  // background ring (12-15 cm) misses the platform and meets only the bumps, so no plane passes
  // the ring test; the platform top is most of the inner sphere. The seed sphere holds a disk of
  // the platform, which only a support clips out of it (support_seed_clip_share).
  Scene s = TableWithBox(false, 9);
  s.in.T_base_camera = CameraLookingDown();
  PaintLikeTheTable(&s, cv::Rect(0, 0, s.in.image.cols, s.in.image.rows), 0.8f);
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> bump(-0.025f, 0.025f);
  for (int y = 0; y < s.in.depth_m.rows; y += 4) {
    for (int x = 0; x < s.in.depth_m.cols; x += 4) {
      s.in.depth_m(cv::Rect(x, y, 4, 4) & cv::Rect(0, 0, s.in.depth_m.cols, s.in.depth_m.rows))
          .setTo(0.8f + bump(rng));
    }
  }
  const cv::Rect platform(87, 57, 64, 64), box(111, 81, 16, 16);  // 0.25 cm per px at 0.74 m
  PaintLikeTheTable(&s, platform, 0.74f);
  PaintLikeTheTable(&s, box, 0.728f);
  s.truth.setTo(0);
  s.truth(box).setTo(255);
  OneClickOptions o;
  o.depth_median_ksize = 1;
  o.depth_step_m = 0;  // the box's 3 cm edge would stop the cut at its top either way
  o.support_near_min_share = 0;
  const OneClickResult off = SegmentAtPixel(s.in, 119, 89, o);
  o.support_near_min_share = 0.35;
  const OneClickResult on = SegmentAtPixel(s.in, 119, 89, o);
  EXPECT_EQ(off.support_plane_base.squaredNorm(), 0.0);
  EXPECT_GT(cv::countNonZero(off.mask & ~s.truth), 0);  // a band of the platform round the box
  // The platform top, base z = 0.06, normal up; none of it in the region.
  EXPECT_NEAR(on.support_plane_base[2], 1.0, 1e-3);
  EXPECT_NEAR(on.support_plane_base[3], -0.06, 2e-3);
  EXPECT_EQ(cv::countNonZero(on.mask & ~s.truth), 0);
  EXPECT_GT(F1(s.truth, on.mask), F1(s.truth, off.mask) + 0.1);
}

TEST(SegmentAtPixel, KeepsTheOtherCanOfASharedPlaneSeedOutWhenTheClickedTopIsWhole) {
  // Two discs 3 cm in radius (about 12 px at 0.73 m), their tops level 7 cm above the table and
  // joined by a level bridge 3.5 cm wide where they touch, all painted like the table: one
  // chapter-3 plane seed holds both, so with own_seed_first_region both are the first region
  // and the neighbour joins. The seed sphere round the clicked disc's centre holds its top whole,
  // open only at the bridge, and beyond the bridge lies the neighbour's wider level top: its part
  // of the shared seed is another object's.
  Scene s = TableWithBox(false, 10);
  s.in.T_base_camera = CameraLookingDown();
  PaintLikeTheTable(&s, cv::Rect(90, 60, 60, 50), 0.8f);
  const cv::Point c1(108, 90), c2(132, 90);
  cv::Mat tops(s.in.depth_m.size(), CV_8U, cv::Scalar(0)), other = tops.clone();
  cv::circle(tops, c1, 12, cv::Scalar(255), -1);
  cv::circle(other, c2, 12, cv::Scalar(255), -1);
  tops |= other;
  tops(cv::Rect(116, 83, 8, 15)).setTo(255);  // the bridge
  PaintLikeTheTable(&s, cv::boundingRect(tops), 0.8f);
  s.in.depth_m.setTo(0.73f, tops);
  s.truth.setTo(0);
  cv::circle(s.truth, c1, 12, cv::Scalar(255), -1);
  OneClickOptions o;
  o.depth_median_ksize = 1;
  o.depth_step_m = 0;  // the tops' 7 cm edge would stop any cut at the tops
  o.own_seed_top_band_m = 0;
  const cv::Mat off = SegmentAtPixel(s.in, c1.x, c1.y, o).mask;
  o.own_seed_top_band_m = 0.003;
  const cv::Mat on = SegmentAtPixel(s.in, c1.x, c1.y, o).mask;
  const int other_px = cv::countNonZero(other);
  EXPECT_GT(cv::countNonZero(off & other), other_px / 2);
  EXPECT_LT(cv::countNonZero(on & other), other_px / 10);
  EXPECT_GT(F1(s.truth, on), 0.85);
}

TEST(OneClickOptions, RejectsOutOfRangeSupportAndConcaveSettings) {
  OneClickOptions o;
  std::string error;
  ASSERT_TRUE(o.IsValid(&error)) << error;
  o.concave_weight_scale = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("concave_weight_scale"), std::string::npos);
  o = OneClickOptions();
  o.support_seed_clip_share = 1.5;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("support_seed_clip_share"), std::string::npos);
  o = OneClickOptions();
  o.support_lo_ransac = 2;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("support_lo_ransac"), std::string::npos);
  o = OneClickOptions();
  o.other_seed_min_share = -0.1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("other_seed_min_share"), std::string::npos);
  o = OneClickOptions();
  o.support_near_min_share = 1.5;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("support_near_min_share"), std::string::npos);
  o = OneClickOptions();
  o.other_seed_max_size_ratio = -1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("other_seed_max_size_ratio"), std::string::npos);
  o = OneClickOptions();
  o.own_seed_first_region = 2;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("own_seed_first_region"), std::string::npos);
  o = OneClickOptions();
  o.support_min_band_m = -0.001;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("support_min_band_m"), std::string::npos);
  o = OneClickOptions();
  o.support_seed_gap_m = -0.001;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("support_seed_gap_m"), std::string::npos);
  o = OneClickOptions();
  o.other_seed_readmit_llr = -1;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("other_seed_readmit_llr"), std::string::npos);
  o = OneClickOptions();
  o.own_seed_top_max_open = 1.5;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("own_seed_top_max_open"), std::string::npos);
}

TEST(FitPlaneRansac, JudgesEveryHypothesisByItsRefitWhenLocallyOptimised) {
  // A 30 cm square of the plane z = 0.8 m with 1.2 mm Gaussian noise, threshold 2.5 mm: a
  // three-point hypothesis is tilted by the noise, its least-squares refits are not.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> at(-0.15, 0.15);
  std::normal_distribution<double> noise(0.0, 0.0012);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 6000; ++i) pts.emplace_back(at(rng), at(rng), 0.8 + noise(rng));
  // The median tilt (degrees) of the hypotheses the accept test is shown.
  auto median_tilt_deg = [&](bool refine_each) {
    std::vector<double> tilt_deg;
    auto accept = [&](const oneclick_detail::Plane& h) {
      tilt_deg.push_back(std::acos(std::min(1.0, std::abs(h.n.z()))) * 180.0 / M_PI);
      return true;
    };
    const oneclick_detail::Plane p =
        oneclick_detail::FitPlaneRansac(pts, 0.0025, 7u, accept, refine_each);
    EXPECT_TRUE(p.valid);
    EXPECT_NEAR(std::abs(p.d), 0.8, 1e-3);
    std::nth_element(tilt_deg.begin(), tilt_deg.begin() + tilt_deg.size() / 2, tilt_deg.end());
    return tilt_deg[tilt_deg.size() / 2];
  };
  const double raw_deg = median_tilt_deg(false), lo_deg = median_tilt_deg(true);
  EXPECT_GT(raw_deg, 0.5);
  EXPECT_LT(lo_deg, 0.25 * raw_deg);
}

TEST(BinnedKde, SmoothsEveryDimensionWithTheGaussianKernel) {
  const float lo[3] = {0, 0, 0}, hi[3] = {16, 16, 16};
  oneclick_detail::BinnedKde kde(3, 16, lo, hi);
  const float at[3] = {8.5f, 8.5f, 8.5f};
  for (int i = 0; i < 1000; ++i) kde.Add(at);
  kde.Finish(1.0);
  double ksum = 0;
  for (int i = -3; i <= 3; ++i) ksum += std::exp(-0.5 * i * i);
  // -ln(p / uniform), p = 0.99 * separable kernel / its sum + 0.01 * uniform (4096 bins).
  auto expected = [&](int dx, int dy, int dz) {
    const double k = std::abs(dx) > 3 || std::abs(dy) > 3 || std::abs(dz) > 3
                         ? 0.0
                         : std::exp(-0.5 * (dx * dx + dy * dy + dz * dz)) / std::pow(ksum, 3);
    return -std::log((0.99 * k + 0.01 / 4096.0) * 4096.0);
  };
  auto neg_log = [&](int bx, int by, int bz) {
    const float x[3] = {bx + 0.5f, by + 0.5f, bz + 0.5f};
    return static_cast<double>(kde.NegLog(x));
  };
  for (const auto& d : std::vector<std::array<int, 3>>{
           {0, 0, 0}, {1, 0, 0}, {-1, 0, 0}, {0, 2, 0}, {0, 0, -3}, {1, -1, 2}, {5, 0, 0}}) {
    EXPECT_NEAR(neg_log(8 + d[0], 8 + d[1], 8 + d[2]), expected(d[0], d[1], d[2]), 1e-4)
        << d[0] << " " << d[1] << " " << d[2];
  }
  const float outside[3] = {-5, 30, 8.5f};  // clamped to the edge bins (0, 15, 8)
  EXPECT_NEAR(kde.NegLog(outside), expected(-8, 7, 0), 1e-4);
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
