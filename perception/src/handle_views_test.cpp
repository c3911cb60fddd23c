#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "armeye/perception/handle_steps.hpp"
#include "depth_testing.hpp"

namespace armeye {
namespace {

// A textured vertical door x = 0.5 m (base frame, z up) seen by a camera looking along +x from
// the base origin, on the arm's line of 9 poses 1 cm apart (reference in the middle).
struct DoorViews {
  Scan scan;
  cv::Mat points_base_m;  // the reference view's exact cloud
};

Eigen::Isometry3d LookingAlongX() {
  Eigen::Matrix3d R;  // columns: camera x, y, z in the base frame
  R.col(0) = -Eigen::Vector3d::UnitY();
  R.col(1) = -Eigen::Vector3d::UnitZ();
  R.col(2) = Eigen::Vector3d::UnitX();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  return T;
}

// The door: textured with 3 mm value noise.
depth_testing::Patch DoorPatch() {
  depth_testing::Patch door;
  door.origin = Eigen::Vector3d(0.5, 0.0, 0.0);
  door.e1 = Eigen::Vector3d::UnitY();
  door.e2 = Eigen::Vector3d::UnitZ();
  door.half_u_m = 0.5;
  door.half_v_m = 0.5;
  door.cell_m = 0.003;
  door.seed = 7;
  return door;
}

// The door and `others` in front of it, rendered from the 9 poses.
DoorViews MakeDoorViews(const std::vector<depth_testing::Patch>& others = {}) {
  std::vector<depth_testing::Patch> patches = {DoorPatch()};
  patches.insert(patches.end(), others.begin(), others.end());
  DoorViews d;
  d.scan = depth_testing::RenderScan(patches, depth_testing::ThesisCamera(0.5),
                                     depth_testing::LinePoses(9, 0.01, LookingAlongX()), 4);
  d.points_base_m =
      DepthToPointsBase(d.scan.ref().gt_depth_m, d.scan.camera, d.scan.ref().T_base_camera);
  return d;
}

double AngleDeg(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return std::acos(std::min(1.0, std::fabs(a.normalized().dot(b.normalized())))) * 180.0 / M_PI;
}

// Step 1's line 3 degrees off and 4 mm behind the door, as on reconstructed untextured paint.
DoorLine TiltedLine() {
  DoorLine line;
  const double a = 3.0 * M_PI / 180.0;
  line.normal = Eigen::Vector2d(std::cos(a), std::sin(a));
  line.point_m = Eigen::Vector2d(0.504, 0.0);
  line.residual_sigma_m = 0.005;
  return line;
}

TEST(RefineDoorLineInViews, BringsALineThreeDegreesOffBackOntoTheDoorTheImagesShow) {
  const DoorViews d = MakeDoorViews();
  DoorLine line = TiltedLine();
  const DoorViewRefinement info =
      RefineDoorLineInViews(d.points_base_m, d.scan, DoorViewOptions{}, &line);
  ASSERT_TRUE(info.refined);
  EXPECT_GE(info.n_points, DoorViewOptions{}.min_pixels);
  EXPECT_EQ(info.n_views, DoorViewOptions{}.max_views);
  EXPECT_LT(AngleDeg(line.normal, Eigen::Vector2d::UnitX()), 0.2);
  EXPECT_GT(line.normal.x(), 0.0);  // the sign is kept
  EXPECT_NEAR(line.normal.dot(line.point_m) / line.normal.norm(), 0.5, 0.001);
  EXPECT_LT(info.residual_sigma_m, 0.001);
  EXPECT_NEAR(info.angle_change_deg, -3.0, 0.2);
}

TEST(RefineDoorLineInViews, KeepsTheLineOfACloudMorePreciseThanTheImages) {
  const DoorViews d = MakeDoorViews();
  DoorLine line = TiltedLine();
  line.residual_sigma_m = 0.00004;  // exact depth
  const DoorViewRefinement info =
      RefineDoorLineInViews(d.points_base_m, d.scan, DoorViewOptions{}, &line);
  EXPECT_FALSE(info.refined);
  EXPECT_NEAR(info.angle_change_deg, -3.0, 0.2);  // what the images said, reported
  EXPECT_EQ(line.normal, TiltedLine().normal);
  DoorViewOptions always;
  always.keep_more_precise_cloud = false;
  EXPECT_TRUE(RefineDoorLineInViews(d.points_base_m, d.scan, always, &line).refined);
}

TEST(RefineDoorLineInViews, KeepsStepOnesLineWhenTheDoorHasNoEdgesToMatch) {
  DoorViews d = MakeDoorViews();
  for (ScanFrame& f : d.scan.frames) f.image.setTo(128);
  DoorLine line = TiltedLine();
  const DoorLine before = line;
  const DoorViewRefinement info =
      RefineDoorLineInViews(d.points_base_m, d.scan, DoorViewOptions{}, &line);
  EXPECT_FALSE(info.refined);
  EXPECT_EQ(info.n_pixels, 0);
  EXPECT_EQ(line.normal, before.normal);
  EXPECT_EQ(line.point_m, before.point_m);
}

TEST(RefineDoorLineInViews, KeepsStepOnesLineWithoutOtherViewsOrWhenTurnedOff) {
  DoorViews d = MakeDoorViews();
  DoorLine line = TiltedLine();
  DoorViewOptions off;
  off.enabled = false;
  EXPECT_FALSE(RefineDoorLineInViews(d.points_base_m, d.scan, off, &line).refined);
  Scan alone = d.scan;
  alone.frames = {d.scan.ref()};
  alone.reference = 0;
  EXPECT_FALSE(RefineDoorLineInViews(d.points_base_m, alone, DoorViewOptions{}, &line).refined);
  EXPECT_EQ(line.normal, TiltedLine().normal);
}

TEST(RefineDoorLineInViews, IgnoresAFrameStandingOutOfTheDoorAndTheDoorItHides) {
  // A textured frame 2 cm proud over the right quarter of the image: its edges are sharp in every
  // view but at another depth, and the door beside it is hidden in some views.
  depth_testing::Patch frame = DoorPatch();
  frame.origin = Eigen::Vector3d(0.48, -0.125, 0.0);
  frame.half_u_m = 0.075;
  frame.seed = 8;
  const DoorViews d = MakeDoorViews({frame});
  DoorLine line = TiltedLine();
  ASSERT_TRUE(RefineDoorLineInViews(d.points_base_m, d.scan, DoorViewOptions{}, &line).refined);
  EXPECT_LT(AngleDeg(line.normal, Eigen::Vector2d::UnitX()), 0.2);
  EXPECT_NEAR(line.normal.dot(line.point_m) / line.normal.norm(), 0.5, 0.001);
}

TEST(RefineDoorLineInViews, RejectsInvalidOptions) {
  const DoorViews d = MakeDoorViews();
  DoorLine line = TiltedLine();
  DoorViewOptions bad;
  bad.sweep_step_m = 0.0;
  EXPECT_THROW(RefineDoorLineInViews(d.points_base_m, d.scan, bad, &line), std::invalid_argument);
  bad = DoorViewOptions{};
  bad.min_pixels = bad.max_pixels + 1;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("min_pixels"), std::string::npos);
}

}  // namespace
}  // namespace armeye
