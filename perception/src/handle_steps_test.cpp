#include "armeye/perception/handle_steps.hpp"

#include "handle_components.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <Eigen/LU>

namespace armeye {
namespace {

constexpr double kPi = 3.14159265358979323846;

double AngleDeg(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  // Lines: the sign of a normal does not matter.
  return std::acos(std::min(1.0, std::fabs(a.normalized().dot(b.normalized())))) * 180.0 / kPi;
}

TEST(RansacIterations, FollowsEquationA1) {
  // k = ln(1 - z) / ln(1 - w^n): 0.99, 0.5, 2 -> 16.008 -> 17.
  EXPECT_EQ(RansacIterations(0.99, 0.5, 2), 17);
  EXPECT_EQ(RansacIterations(0.99, 0.4, 2), 27);  // 26.4
  EXPECT_EQ(RansacIterations(0.99, 1.0, 2), 1);
  EXPECT_GT(RansacIterations(0.99, 1e-6, 2), 1000000);
}

TEST(FitDoorLine, FindsTheDoorAmongSixtyPercentOutliers) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.002);
  std::uniform_real_distribution<double> along(-0.3, 0.3), box(-0.5, 0.5);
  const Eigen::Vector2d normal(std::cos(0.6), std::sin(0.6)), dir(-normal.y(), normal.x());
  const Eigen::Vector2d on(0.7, -0.2);
  std::vector<Eigen::Vector2f> pts;
  for (int i = 0; i < 4000; ++i)
    pts.push_back((on + dir * along(rng) + normal * noise(rng)).cast<float>());
  // Outliers: uniform clutter and a shorter parallel structure 5 cm in front (a wall edge).
  for (int i = 0; i < 4500; ++i)
    pts.push_back((on + Eigen::Vector2d(box(rng), box(rng))).cast<float>());
  for (int i = 0; i < 1500; ++i)
    pts.push_back(
        (on + dir * (0.2 + 0.1 * along(rng)) + normal * (0.05 + noise(rng))).cast<float>());
  std::shuffle(pts.begin(), pts.end(), rng);

  DoorLine line;
  ASSERT_TRUE(FitDoorLine(pts, DoorLineOptions{}, &line));
  EXPECT_LT(AngleDeg(line.normal, normal), 0.3);
  EXPECT_LT(std::fabs(line.normal.dot(line.point_m - on)), 0.001);
  // The door's points plus the clutter that falls within 1 cm of it (about 2 % of 4500 * 0.6 m).
  EXPECT_GE(line.n_inliers, 4000);
  EXPECT_LT(line.n_inliers, 4200);
  // Adaptive eq. A.1 stops far below the cap once w ~ 0.4 is seen.
  EXPECT_LE(line.iterations, RansacIterations(0.99, 0.2, 2));
}

TEST(FitDoorLine, KeepsTheDoorWhenATiltedLineAlsoCatchesAFrameTwoCentimetresProud) {
  // The door suite's partial-lever-lock-wood in plan, from exact depth: the door x = 0.5 for y
  // in [-0.06, 0.1] (58 % of the points), a frame face x = 0.48 for y in [-0.12, -0.06] (29 %,
  // denser: it is nearer), the handle's rose 9 mm proud and its lever 6 cm proud. A line tilted
  // ~7 degrees through door, rose and frame stays within t = 1 cm of most points, and its
  // truncated quadratic at t is as low as the door's; at the default score truncation it is not.
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.0002);
  std::uniform_real_distribution<double> door_y(-0.06, 0.1), frame_y(-0.12, -0.06),
      rose_y(-0.03, 0.02), lever_y(-0.01, 0.08);
  std::vector<Eigen::Vector2f> pts;
  auto add = [&](int n, double x, std::uniform_real_distribution<double>& y) {
    for (int i = 0; i < n; ++i)
      pts.emplace_back(static_cast<float>(x + noise(rng)), static_cast<float>(y(rng)));
  };
  add(6000, 0.5, door_y);
  add(3000, 0.48, frame_y);
  add(700, 0.491, rose_y);
  add(700, 0.441, lever_y);
  std::shuffle(pts.begin(), pts.end(), rng);
  DoorLine line;
  ASSERT_TRUE(FitDoorLine(pts, DoorLineOptions{}, &line, Eigen::Vector2d(1.0, 0.14)));
  EXPECT_LT(AngleDeg(line.normal, Eigen::Vector2d::UnitX()), 0.2);
  EXPECT_NEAR(line.point_m.x(), 0.5, 0.001);
  DoorLineOptions at_t;
  at_t.score_threshold_m = 0.0;  // truncation at t, as before
  DoorLine tilted;
  ASSERT_TRUE(FitDoorLine(pts, at_t, &tilted, Eigen::Vector2d(1.0, 0.14)));
  EXPECT_GT(AngleDeg(tilted.normal, Eigen::Vector2d::UnitX()), 3.0)
      << "the case no longer separates the two truncations";
  DoorLineOptions bad;
  bad.score_threshold_m = -0.001;
  EXPECT_THROW(FitDoorLine(pts, bad, &line), std::invalid_argument);
}

TEST(FitDoorLine, RefinesANoisyDoorToItsFixedPointNotPartWayThere) {
  // Reconstructed untextured paint in plan: the door x = 0.5 over 20 cm with 6 mm depth noise,
  // the frame's face 2 cm proud beside it (10 % of the points). One sample through two noisy
  // points starts degrees off; the band within t of a tilted line holds the door only where the
  // line is near it, so each least-squares refinement moves it only part of the way back.
  std::normal_distribution<double> noise(0.0, 0.006);
  std::uniform_real_distribution<double> door_y(-0.1, 0.1), frame_y(-0.16, -0.1);
  double worst_three = 0.0, worst_fixed = 0.0, sum_three = 0.0;
  for (std::uint64_t seed = 1; seed <= 16; ++seed) {
    std::mt19937 rng(static_cast<unsigned>(seed));
    std::vector<Eigen::Vector2f> pts;
    for (int i = 0; i < 14000; ++i)
      pts.emplace_back(static_cast<float>(0.5 + noise(rng)), static_cast<float>(door_y(rng)));
    for (int i = 0; i < 1500; ++i)
      pts.emplace_back(static_cast<float>(0.48 + 0.3 * noise(rng)),
                       static_cast<float>(frame_y(rng)));
    std::shuffle(pts.begin(), pts.end(), rng);
    DoorLineOptions fixed;
    fixed.seed = seed;
    fixed.min_iterations = 1;
    fixed.max_iterations = 1;  // one sample, through two noisy door points (or one of the frame)
    DoorLineOptions three = fixed;
    three.refine_iterations = 3;
    DoorLine a, b;
    ASSERT_TRUE(FitDoorLine(pts, fixed, &a));
    ASSERT_TRUE(FitDoorLine(pts, three, &b));
    worst_fixed = std::max(worst_fixed, AngleDeg(a.normal, Eigen::Vector2d::UnitX()));
    worst_three = std::max(worst_three, AngleDeg(b.normal, Eigen::Vector2d::UnitX()));
    sum_three += AngleDeg(b.normal, Eigen::Vector2d::UnitX());
  }
  EXPECT_LT(worst_fixed, 0.3);
  EXPECT_GT(sum_three / 16, 1.0) << "three refinements now reach the door: the case is too easy";
  EXPECT_GT(worst_three, 5.0);
}

TEST(FitDoorLine, SkipsLinesThatDoNotFaceTheCamera) {
  // A door x = 0.5 (normal along x) holding 30 % of the points and the side face of a protruding
  // wall y = -0.1 for x in [0.3, 0.5] (normal along y) holding 70 %: the camera at the origin
  // looks along +x.
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.001);
  std::uniform_real_distribution<double> door_y(-0.1, 0.3), side_x(0.3, 0.5);
  std::vector<Eigen::Vector2f> pts;
  for (int i = 0; i < 3000; ++i)
    pts.emplace_back(static_cast<float>(0.5 + noise(rng)), static_cast<float>(door_y(rng)));
  for (int i = 0; i < 7000; ++i)
    pts.emplace_back(static_cast<float>(side_x(rng)), static_cast<float>(-0.1 + noise(rng)));
  std::shuffle(pts.begin(), pts.end(), rng);
  DoorLine unprimed, primed;
  ASSERT_TRUE(FitDoorLine(pts, DoorLineOptions{}, &unprimed));
  EXPECT_GT(std::fabs(unprimed.normal.y()), 0.99);  // the side face wins on points alone
  ASSERT_TRUE(FitDoorLine(pts, DoorLineOptions{}, &primed, Eigen::Vector2d(1.0, 0.05)));
  EXPECT_GT(std::fabs(primed.normal.x()), 0.9999);
  EXPECT_NEAR(primed.point_m.x(), 0.5, 0.001);
  // Nothing faces the camera: no line.
  std::vector<Eigen::Vector2f> side(pts.size());
  std::transform(pts.begin(), pts.end(), side.begin(),
                 [](const Eigen::Vector2f& p) { return Eigen::Vector2f(p.x(), -0.1f); });
  DoorLine none;
  EXPECT_FALSE(FitDoorLine(side, DoorLineOptions{}, &none, Eigen::Vector2d(1.0, 0.0)));
  DoorLineOptions bad;
  bad.max_view_angle_deg = 0.0;
  EXPECT_THROW(FitDoorLine(pts, bad, &none), std::invalid_argument);
}

TEST(FitDoorLine, IsDeterministicForAGivenSeed) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<Eigen::Vector2f> pts;
  for (int i = 0; i < 500; ++i) pts.emplace_back(u(rng), 0.001f * u(rng));
  for (int i = 0; i < 500; ++i) pts.emplace_back(u(rng), u(rng));
  DoorLine a, b;
  ASSERT_TRUE(FitDoorLine(pts, DoorLineOptions{}, &a));
  ASSERT_TRUE(FitDoorLine(pts, DoorLineOptions{}, &b));
  EXPECT_EQ(a.normal, b.normal);
  EXPECT_EQ(a.n_inliers, b.n_inliers);
}

TEST(FitDoorLine, RejectsTooFewOrCoincidentPoints) {
  DoorLine line;
  EXPECT_FALSE(FitDoorLine({}, DoorLineOptions{}, &line));
  EXPECT_FALSE(FitDoorLine({Eigen::Vector2f(1, 2)}, DoorLineOptions{}, &line));
  EXPECT_FALSE(FitDoorLine(std::vector<Eigen::Vector2f>(50, Eigen::Vector2f(1, 2)),
                           DoorLineOptions{}, &line));
  DoorLineOptions bad;
  bad.inlier_threshold_m = 0;
  EXPECT_THROW(FitDoorLine({Eigen::Vector2f(0, 0), Eigen::Vector2f(1, 0)}, bad, &line),
               std::invalid_argument);
}

// Exact eq. 2.11 over every value (no bins, no truncation), for reference.
double ExactMeanShift(const std::vector<float>& x, double y, double h) {
  for (int it = 0; it < 10000; ++it) {
    double num = 0, den = 0;
    for (float v : x) {
      const double w = std::exp(-(y - v) * (y - v) / (h * h));
      num += w * v;
      den += w;
    }
    const double next = num / den;
    if (std::fabs(next - y) < 1e-9) return next;
    y = next;
  }
  return y;
}

TEST(MeanShift1D, FindsThreeKnownModesAndLabelsTheirPoints) {
  std::mt19937 rng(11);
  const double centre[3] = {-0.05, 0.0, 0.04};
  const int count[3] = {20000, 3000, 800};
  std::vector<float> x;
  std::vector<int> truth;
  for (int m = 0; m < 3; ++m) {
    std::normal_distribution<double> g(centre[m], 0.002);
    for (int i = 0; i < count[m]; ++i) {
      x.push_back(static_cast<float>(g(rng)));
      truth.push_back(m);
    }
  }
  const MeanShiftResult r = MeanShift1D(x, MeanShiftOptions{});
  ASSERT_EQ(r.modes_m.size(), 3u);
  for (int m = 0; m < 3; ++m) {
    EXPECT_NEAR(r.modes_m[static_cast<std::size_t>(m)], centre[m], 0.0005);
    // The binned, truncated iteration lands where the exact one does (bins are 0.5 mm).
    EXPECT_NEAR(r.modes_m[static_cast<std::size_t>(m)],
                ExactMeanShift(x, r.modes_m[static_cast<std::size_t>(m)], 0.01), 1e-5);
  }
  int wrong = 0;
  for (std::size_t i = 0; i < x.size(); ++i) wrong += r.labels[i] != truth[i] ? 1 : 0;
  EXPECT_EQ(wrong, 0);
  EXPECT_EQ(r.counts[0] + r.counts[1] + r.counts[2], static_cast<int>(x.size()));
  EXPECT_EQ(r.n_seed_assigned + r.n_individual, static_cast<int>(x.size()));
  // Most values are assigned by lying between a seed and its mode (the thesis' shortcut).
  EXPECT_GT(r.n_seed_assigned, static_cast<int>(0.95 * x.size()));
  EXPECT_EQ(r.n_seeds, 1000);
  ASSERT_EQ(r.valley_density.size(), 2u);
  EXPECT_LT(r.valley_density[0], 0.03 * r.mode_density[1]);
  EXPECT_LT(r.valley_density[1], 0.15 * r.mode_density[2]);  // 4 h apart: the door's tail
  EXPECT_LT(r.LowestDensityBetween(0, 2), r.mode_density[2]);
}

TEST(MeanShift1D, MergesWhatTheBandwidthCannotSeparate) {
  std::mt19937 rng(5);
  std::normal_distribution<double> a(0.0, 0.002), b(0.006, 0.002);  // 0.6 h apart
  std::vector<float> x;
  for (int i = 0; i < 5000; ++i) x.push_back(static_cast<float>(a(rng)));
  for (int i = 0; i < 5000; ++i) x.push_back(static_cast<float>(b(rng)));
  const MeanShiftResult r = MeanShift1D(x, MeanShiftOptions{});
  ASSERT_EQ(r.modes_m.size(), 1u);
  EXPECT_NEAR(r.modes_m[0], 0.003, 0.0005);
}

TEST(MeanShift1D, ShiftsIsolatedValuesIndividually) {
  std::vector<float> x(2000, 0.0f);
  for (int i = 0; i < 2000; ++i) x[static_cast<std::size_t>(i)] = 0.0001f * (i % 7);
  x.push_back(0.5f);  // far from everything: its own mode
  MeanShiftOptions o;
  o.n_seeds = 10;
  const MeanShiftResult r = MeanShift1D(x, o);
  ASSERT_EQ(r.modes_m.size(), 2u);
  EXPECT_NEAR(r.modes_m[1], 0.5, 1e-6);
  EXPECT_EQ(r.counts[1], 1);
  EXPECT_GE(r.n_individual, 1);
}

TEST(MeanShift1D, HandlesEmptyInputAndRejectsNonFiniteValues) {
  EXPECT_TRUE(MeanShift1D({}, MeanShiftOptions{}).modes_m.empty());
  EXPECT_THROW(MeanShift1D({0.0f, NAN}, MeanShiftOptions{}), std::invalid_argument);
  MeanShiftOptions bad;
  bad.bandwidth_m = -1;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("bandwidth"), std::string::npos);
}

TEST(MeanShift1D, CoarsensTheBinsForAHugeRange) {
  std::vector<float> x{0.0f, 0.001f, 0.002f, 1000.0f};
  MeanShiftOptions o;
  o.max_bins = 1000;
  const MeanShiftResult r = MeanShift1D(x, o);
  EXPECT_GT(r.bin_m, 0.5);
  EXPECT_EQ(r.modes_m.size(), 2u);
}

TEST(LabelClusterComponents, SplitsClustersIntoEightConnectedComponents) {
  cv::Mat ids(6, 8, CV_32S, cv::Scalar(-1));
  ids.col(0).setTo(0);    // a strip through the image (component 0)
  ids.at<int>(1, 3) = 1;  // a diagonal pair: one component under 8-connectivity
  ids.at<int>(2, 4) = 1;
  ids.at<int>(4, 3) = 1;  // the same cluster elsewhere: another component
  ids.at<int>(1, 5) = 2;  // a different cluster touching the pair: separate
  cv::Mat comp;
  std::vector<ComponentStats> stats;
  ASSERT_EQ(LabelClusterComponents(ids, &comp, &stats), 4);
  EXPECT_EQ(comp.at<int>(0, 0), 0);
  EXPECT_EQ(comp.at<int>(1, 3), comp.at<int>(2, 4));
  EXPECT_NE(comp.at<int>(1, 3), comp.at<int>(4, 3));
  EXPECT_NE(comp.at<int>(1, 5), comp.at<int>(2, 4));
  EXPECT_EQ(comp.at<int>(0, 1), -1);
  const ComponentStats& strip = stats[0];
  EXPECT_EQ(strip.cluster, 0);
  EXPECT_EQ(strip.n_pixels, 6);
  EXPECT_EQ(strip.min_row, 0);
  EXPECT_EQ(strip.max_row, 5);
  const ComponentStats& pair = stats[static_cast<std::size_t>(comp.at<int>(1, 3))];
  EXPECT_EQ(pair.n_pixels, 2);
  EXPECT_EQ(pair.min_col, 3);
  EXPECT_EQ(pair.max_col, 4);
}

TEST(LabelClusterComponents, GivesTheSameLabelsAsThePixelLabellerOnRandomClusters) {
  // The run-based labelling must give exactly the labels (and raster numbering) of the
  // pixel-by-pixel union-find on blotchy random cluster images, where every 8-neighbour
  // configuration occurs, and stats that agree with the labels.
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    cv::Mat ids(37, 53, CV_32S);
    std::uniform_int_distribution<int> cluster(-1, trial % 2 == 0 ? 1 : 3);
    for (int r = 0; r < ids.rows; ++r)
      for (int c = 0; c < ids.cols; ++c)
        ids.at<int>(r, c) = (c > 0 && rng() % 3 != 0) ? ids.at<int>(r, c - 1) : cluster(rng);
    const int* id = ids.ptr<int>();
    std::vector<int> pixel(ids.total());
    const int n_pixel = detail::LabelComponents8(
        ids.cols, 0, ids.rows, 0, ids.cols, [&](int i) { return id[i] >= 0; },
        [&](int i, int j) { return id[i] == id[j]; }, pixel.data());
    cv::Mat comp;
    std::vector<ComponentStats> stats;
    ASSERT_EQ(LabelClusterComponents(ids, &comp, &stats), n_pixel);
    ASSERT_GT(n_pixel, 20);
    EXPECT_EQ(std::vector<int>(comp.begin<int>(), comp.end<int>()), pixel);
    std::vector<int> count(static_cast<std::size_t>(n_pixel), 0);
    for (int r = 0; r < ids.rows; ++r)
      for (int c = 0; c < ids.cols; ++c) {
        const int l = comp.at<int>(r, c);
        if (l < 0) continue;
        const ComponentStats& s = stats[static_cast<std::size_t>(l)];
        ++count[static_cast<std::size_t>(l)];
        EXPECT_EQ(s.cluster, ids.at<int>(r, c));
        EXPECT_TRUE(r >= s.min_row && r <= s.max_row && c >= s.min_col && c <= s.max_col);
      }
    for (int l = 0; l < n_pixel; ++l)
      EXPECT_EQ(stats[static_cast<std::size_t>(l)].n_pixels, count[static_cast<std::size_t>(l)]);
  }
}

TEST(SelectNonNegative, PicksWhatNthElementPicksAmongTiesZerosAndOutliers) {
  std::mt19937 rng(11);
  std::exponential_distribution<float> spread(300.0f);
  for (int trial = 0; trial < 30; ++trial) {
    std::vector<float> v(static_cast<std::size_t>(1 + trial * 97));
    for (float& e : v) e = trial % 3 == 0 ? std::round(spread(rng) * 1e4f) / 1e4f : spread(rng);
    v[0] = 0.0f;
    if (v.size() > 2) v[1] = 5.0f;  // one far outlier stretches the histogram
    for (const std::size_t k : {std::size_t{0}, v.size() / 2, v.size() - 1}) {
      std::vector<float> sorted = v, scratch;
      std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(k),
                       sorted.end());
      EXPECT_EQ(detail::SelectNonNegative(v, k, &scratch), sorted[k]) << "trial " << trial;
    }
  }
  std::vector<float> scratch;  // all zeros: one bin
  EXPECT_EQ(detail::SelectNonNegative({0.0f, 0.0f, 0.0f}, 1, &scratch), 0.0f);
}

TEST(FitHandleBox, RecoversAKnownRotatedCuboid) {
  const double yaw = 0.4, tilt = 25.0 * kPi / 180.0;
  const Eigen::Vector3d n(std::cos(yaw), std::sin(yaw), 0.0);
  const Eigen::Vector3d across(-n.y(), n.x(), 0.0), up = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d long_axis = std::cos(tilt) * across + std::sin(tilt) * up;
  const Eigen::Vector3d second = n.cross(long_axis);
  const double door_offset = 0.3;
  const Eigen::Vector3d size(0.12, 0.02, 0.06);
  const Eigen::Vector3d centre = Eigen::Vector3d(0.8, 0.2, 1.0) +
                                 n * (door_offset - n.dot(Eigen::Vector3d(0.8, 0.2, 1.0))) +
                                 n * 0.5 * size.z();  // the back face on the door
  // The surfaces a camera in front would see: the front face and the four sides.
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i <= 60; ++i)
    for (int j = 0; j <= 10; ++j)
      for (int k = 0; k <= 10; ++k) {
        const double a = i / 60.0 - 0.5, b = j / 10.0 - 0.5, c = k / 10.0 - 0.5;
        const bool front = k == 10, side = i == 0 || i == 60 || j == 0 || j == 10;
        if (!front && !side) continue;
        pts.push_back((centre + long_axis * a * size.x() + second * b * size.y() + n * c * size.z())
                          .cast<float>());
      }
  const OrientedBox box = FitHandleBox(pts, n, door_offset);
  EXPECT_NEAR(std::fabs(box.axes.row(0).dot(long_axis)), 1.0, 1e-6);
  EXPECT_NEAR(box.axes.row(2).dot(n), 1.0, 1e-12);
  EXPECT_NEAR(box.axes.determinant(), 1.0, 1e-9);
  EXPECT_LT((box.size_m - size).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((box.center_m - centre).norm(), 1e-6);
}

TEST(FitHandleBox, ReachesFromTheDoorPlaneToTheFarthestPoint) {
  const Eigen::Vector3d n = Eigen::Vector3d::UnitX();
  // Only a front face 5 cm in front of the door at x = 0.
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 5; ++j) pts.emplace_back(0.05f, 0.005f * i, 1.0f + 0.004f * j);
  const OrientedBox box = FitHandleBox(pts, n, 0.0);
  EXPECT_NEAR(box.size_m.z(), 0.05, 1e-6);
  EXPECT_NEAR(box.center_m.x(), 0.025, 1e-6);
  EXPECT_THROW(FitHandleBox(pts, Eigen::Vector3d(0.6, 0, 0.8), 0.0), std::invalid_argument);
}

TEST(FitHandleBox, PutsTheFrontFaceAtTheTrimmedQuantileNotAtAFewOutliers) {
  const Eigen::Vector3d n = Eigen::Vector3d::UnitX();
  // A front face 5 cm in front of the door at x = 0 (2000 points) and 4 depth outliers 2 cm
  // further out.
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 100; ++i)
    for (int j = 0; j < 20; ++j) pts.emplace_back(0.05f, 0.001f * i, 1.0f + 0.001f * j);
  for (int k = 0; k < 4; ++k) pts.emplace_back(0.07f, 0.01f * k, 1.01f);
  EXPECT_NEAR(FitHandleBox(pts, n, 0.0).size_m.z(), 0.07, 1e-6);  // the thesis: every point
  const OrientedBox trimmed = FitHandleBox(pts, n, 0.0, 0.9, 0.005);
  EXPECT_NEAR(trimmed.size_m.z(), 0.05, 1e-6);
  // The in-plane extents still enclose every point.
  EXPECT_NEAR(trimmed.size_m.x(), 0.099, 2e-5);
  EXPECT_NEAR(trimmed.size_m.y(), 0.019, 2e-5);
  EXPECT_THROW(FitHandleBox(pts, n, 0.0, 0.9, 0.5), std::invalid_argument);
}

TEST(RejectSpecks, CutsOffOutliersButKeepsAThinLever) {
  // A plate 4 cm in front of the door seen as a 30 x 20 pixel patch, a one-pixel-high lever
  // attached to it, and a 3 x 3 speck of depth outliers 2 cm further out touching the plate.
  cv::Mat pts(40, 80, CV_32FC3, cv::Scalar(NAN, NAN, NAN));
  cv::Mat mask(40, 80, CV_8U, cv::Scalar(0));
  auto set = [&](int r, int c, float out) {
    pts.at<cv::Vec3f>(r, c) = cv::Vec3f(out, 0.0003f * c, 1.0f - 0.0003f * r);
    mask.at<std::uint8_t>(r, c) = 255;
  };
  for (int r = 10; r < 30; ++r)
    for (int c = 10; c < 40; ++c) set(r, c, 0.04f);
  for (int c = 40; c < 75; ++c) set(20, c, 0.04f);  // the thin lever
  for (int r = 7; r < 10; ++r)
    for (int c = 20; c < 23; ++c) set(r, c, 0.06f);  // the speck
  int removed = -1;
  const cv::Mat kept = RejectSpecks(pts, mask, SpeckOptions{}, &removed);
  EXPECT_EQ(removed, 9);
  EXPECT_EQ(kept.at<std::uint8_t>(20, 74), 255);
  EXPECT_EQ(kept.at<std::uint8_t>(8, 21), 0);
  EXPECT_EQ(cv::countNonZero(kept), 600 + 35);

  SpeckOptions off;
  off.enabled = false;
  EXPECT_EQ(cv::countNonZero(RejectSpecks(pts, mask, off, &removed)), 600 + 35 + 9);
  EXPECT_EQ(removed, 0);
}

}  // namespace
}  // namespace armeye
