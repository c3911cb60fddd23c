#include <cmath>

#include <gtest/gtest.h>

#include "armeye/core/camera.hpp"
#include "armeye/perception/handle.hpp"
#include "armeye/perception/handle_eval.hpp"
#include "armeye/perception/handle_overlay.hpp"
#include "handle_test_scene.hpp"

namespace armeye {
namespace {

using test_scene::DoorScene;
using test_scene::DoorSceneParams;
using test_scene::MakeDoorScene;

struct SceneRun {
  DoorScene scene;
  cv::Mat points;
  HandleResult result;
};

SceneRun Find(const DoorSceneParams& params, double noise_m = 0.0,
              const HandleOptions& options = {}) {
  SceneRun run{MakeDoorScene(params), {}, {}};
  const cv::Mat depth = run.scene.RenderDepth(noise_m);
  run.points = DepthToPointsBase(depth, run.scene.camera, run.scene.T_base_camera);
  run.result = FindHandle(run.points, run.scene.T_base_camera.translation(), options);
  return run;
}

TEST(FindHandle, FindsALeverBesideAWallEdgeThatIsLargerThanIt) {
  const SceneRun run = Find(DoorSceneParams{});
  ASSERT_TRUE(run.result.found()) << run.result.detail;
  const OrientedBox truth = run.scene.HandleTruth();
  const HandleErrors e = CompareHandleBoxes(truth, run.result.box, run.result.door_normal_base);
  EXPECT_LT(e.normal_error_deg, 0.1);
  EXPECT_LT(e.center_error_m, 0.003);
  EXPECT_GT(e.iou, 0.8);
  // The wall strip (through the view, 4 cm out) is not part of the handle.
  EXPECT_EQ(cv::countNonZero(run.result.handle_mask.colRange(run.points.cols - 5, run.points.cols)),
            0);
  EXPECT_GE(run.result.cluster_offsets_m.size(), 3u);  // door, wall, handle parts
  EXPECT_GT(run.result.confidence.separation_m, 0.02);
  EXPECT_LT(run.result.confidence.valley_ratio, 0.4);  // the wall's cluster lies between
  EXPECT_GT(run.result.confidence.fill_fraction, 0.3);
  EXPECT_GT(run.result.confidence.door_inlier_fraction, 0.4);
  EXPECT_EQ(run.result.n_points, cv::countNonZero(run.result.handle_mask));
}

TEST(FindHandle, FindsATiltedLeverOnAnotherDoorYaw) {
  DoorSceneParams p;
  p.door_yaw_rad = -1.1;
  p.handle_angle_rad = 0.35;
  const SceneRun run = Find(p);
  ASSERT_TRUE(run.result.found()) << run.result.detail;
  const HandleErrors e =
      CompareHandleBoxes(run.scene.HandleTruth(), run.result.box, run.result.door_normal_base);
  EXPECT_LT(e.normal_error_deg, 0.1);
  EXPECT_LT(e.center_error_m, 0.004);
  EXPECT_GT(e.iou, 0.7);
}

TEST(FindHandle, FindsASphericalKnobWithNoisyDepth) {
  DoorSceneParams p;
  p.lever = false;
  const SceneRun run = Find(p, 0.001);
  ASSERT_TRUE(run.result.found()) << run.result.detail;
  const HandleErrors e =
      CompareHandleBoxes(run.scene.HandleTruth(), run.result.box, run.result.door_normal_base);
  EXPECT_LT(e.normal_error_deg, 0.5);
  EXPECT_LT(e.center_error_m, 0.005);
  EXPECT_GT(e.iou, 0.6);
}

TEST(FindHandle, ThesisSettingsStillFindTheLeverBar) {
  const SceneRun run = Find(DoorSceneParams{}, 0.0, HandleOptions::Thesis());
  ASSERT_TRUE(run.result.found()) << run.result.detail;
  // The bar's front face is 6.8 cm out; the box reaches from the door to it.
  EXPECT_NEAR(run.result.box.size_m.z(), 0.068, 0.002);
}

TEST(FindHandle, TakesTheDoorBehindAProtrudingWallThatFillsMostOfTheView) {
  DoorSceneParams p;
  p.wall_edge = false;
  p.lever = false;
  DoorScene scene = MakeDoorScene(p);
  // The knob 5 cm left of the view centre; a wall 8 cm in front of the door from 1 cm left of
  // the centre across the rest of the view (more points than the door).
  scene.boxes.clear();
  scene.spheres.clear();
  scene.boxes.push_back(
      {scene.OnDoor(-0.05, 0, 0.005), scene.DoorAxes(), {0.02, 0.02, 0.005}, true});
  scene.spheres.push_back({scene.OnDoor(-0.05, 0, 0.035), 0.02, true});
  scene.boxes.push_back({scene.OnDoor(0.14, 0, 0.04), scene.DoorAxes(), {0.15, 2.0, 0.04}, false});
  const cv::Mat points = DepthToPointsBase(scene.RenderDepth(), scene.camera, scene.T_base_camera);
  const HandleResult r = FindHandle(points, scene.T_base_camera.translation());
  ASSERT_TRUE(r.found()) << r.detail;
  EXPECT_EQ(r.confidence.door_behind_steps, 1);
  EXPECT_NEAR(r.door_normal_base.dot(scene.door_normal), 1.0, 1e-4);
  EXPECT_NEAR(r.door_offset_m, scene.door_normal.dot(scene.door_point), 0.001);
  EXPECT_GT(OrientedBoxIoU(scene.HandleTruth(), r.box), 0.7);
  // The thesis takes the wall for the door: the knob lies behind it.
  HandleOptions first_line;
  first_line.door_behind_min_fraction = 0.0;
  const HandleResult t = FindHandle(points, scene.T_base_camera.translation(), first_line);
  EXPECT_NEAR(t.door_offset_m, scene.door_normal.dot(scene.door_point) + 0.08, 0.001);
  EXPECT_FALSE(t.found());
}

TEST(FindHandle, FitsTheDoorToTheConfidentPointsWhenGivenAConfidence) {
  const DoorScene scene = MakeDoorScene(DoorSceneParams{});
  cv::Mat depth = scene.RenderDepth();
  // Four of five columns are a slanted guess (+-2 cm across the view, as on untextured paint)
  // with a low confidence; every fifth column is exact and confident.
  cv::Mat confidence(depth.size(), CV_32F, cv::Scalar(0.9f));
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u) {
      if (u % 5 == 0) continue;
      depth.at<float>(v, u) += static_cast<float>(0.04 * (u / (depth.cols - 1.0) - 0.5));
      confidence.at<float>(v, u) = 0.1f;
    }
  const cv::Mat points = DepthToPointsBase(depth, scene.camera, scene.T_base_camera);
  const Eigen::Vector3d cam = scene.T_base_camera.translation();
  auto normal_error_deg = [&](const HandleResult& r) {
    return std::acos(std::min(1.0, r.door_normal_base.dot(scene.door_normal))) * 180.0 / M_PI;
  };
  const HandleResult all = FindHandle(points, cam);
  EXPECT_GT(normal_error_deg(all), 3.0);
  const HandleResult confident = FindHandle(points, cam, HandleOptions{}, confidence);
  EXPECT_LT(normal_error_deg(confident), 0.2);
  EXPECT_LT(confident.confidence.n_door_fit_points, all.n_finite_points / 4);
  EXPECT_THROW(FindHandle(points, cam, HandleOptions{}, cv::Mat(3, 3, CV_32F)),
               std::invalid_argument);
}

TEST(FindHandle, TakesTheRoseWhenDoorNoiseHidesItsOffsetButNotItsExcess) {
  // 5 mm depth noise: a rose 1 cm out is within 4 noise sigmas of the door, but the door-cluster
  // points near the handle at +1 cm outnumber those at -1 cm.
  DoorSceneParams p;
  p.wall_edge = false;
  HandleOptions no_band;
  no_band.grow_excess_band = false;
  const SceneRun without = Find(p, 0.005, no_band);
  const SceneRun with = Find(p, 0.005);
  ASSERT_TRUE(without.result.found()) << without.result.detail;
  ASSERT_TRUE(with.result.found()) << with.result.detail;
  const OrientedBox truth = with.scene.HandleTruth();  // 5 cm rose, 2 cm bar
  EXPECT_LT(without.result.box.size_m.y(), 0.035);
  EXPECT_GT(with.result.box.size_m.y(), 0.045);
  EXPECT_GT(with.result.confidence.grow_band_m[1], with.result.confidence.grow_band_m[0]);
  EXPECT_GT(OrientedBoxIoU(truth, with.result.box),
            OrientedBoxIoU(truth, without.result.box) + 0.1);
  const double with_m =
      CompareHandleBoxes(truth, with.result.box, with.result.door_normal_base).center_error_m;
  const double without_m =
      CompareHandleBoxes(truth, without.result.box, without.result.door_normal_base).center_error_m;
  EXPECT_LT(with_m, 0.008);
  EXPECT_LT(with_m, without_m);
}

TEST(FindHandle, ReportsSingleClusterWhenHandleIsFlush) {
  DoorSceneParams p;
  p.wall_edge = false;
  DoorScene scene = MakeDoorScene(p);
  scene.boxes.clear();
  scene.spheres.clear();
  // A 3 mm plate: within the kernel of the door.
  scene.boxes.push_back({scene.OnDoor(0, 0, 0.0015), scene.DoorAxes(), {0.03, 0.03, 0.0015}, true});
  const cv::Mat points = DepthToPointsBase(scene.RenderDepth(), scene.camera, scene.T_base_camera);
  const HandleResult r = FindHandle(points, scene.T_base_camera.translation());
  EXPECT_EQ(r.status, HandleStatus::kSingleCluster);
  EXPECT_FALSE(r.found());
  EXPECT_STREQ(ToString(r.status), "single_cluster");
  EXPECT_NEAR(r.door_normal_base.dot(scene.door_normal), 1.0, 1e-4);
  EXPECT_EQ(cv::countNonZero(r.handle_mask), 0);
}

TEST(FindHandle, ReportsNoHandleWhenOnlyStructureSticksOut) {
  DoorSceneParams p;
  DoorScene scene = MakeDoorScene(p);
  scene.boxes.resize(0);
  scene.boxes.push_back({scene.OnDoor(0.175, 0, 0.02), scene.DoorAxes(), {0.1, 2.0, 0.02}, false});
  const cv::Mat points = DepthToPointsBase(scene.RenderDepth(), scene.camera, scene.T_base_camera);
  const HandleResult r = FindHandle(points, scene.T_base_camera.translation());
  EXPECT_EQ(r.status, HandleStatus::kNoHandle);
  EXPECT_FALSE(r.detail.empty());
}

TEST(FindHandle, ReportsEmptyInputForEmptyAndAllNanClouds) {
  const Eigen::Vector3d cam(0, 0, 1);
  const HandleResult empty = FindHandle(cv::Mat(), cam);
  EXPECT_EQ(empty.status, HandleStatus::kEmptyInput);
  const HandleResult nan = FindHandle(cv::Mat(48, 64, CV_32FC3, cv::Scalar(NAN, NAN, NAN)), cam);
  EXPECT_EQ(nan.status, HandleStatus::kEmptyInput);
  EXPECT_EQ(nan.n_finite_points, 0);
  EXPECT_EQ(nan.handle_mask.size(), cv::Size(64, 48));
  EXPECT_STREQ(ToString(nan.status), "empty_input");
}

TEST(FindHandle, ReportsNoDoorForScatteredPoints) {
  cv::Mat pts(60, 80, CV_32FC3);
  cv::randu(pts, cv::Scalar(-1, -1, -1), cv::Scalar(1, 1, 1));
  const HandleResult r = FindHandle(pts, Eigen::Vector3d(0, 0, 0));
  EXPECT_EQ(r.status, HandleStatus::kNoDoor);
  EXPECT_LT(r.confidence.door_inlier_fraction, 0.1);
}

TEST(FindHandle, RejectsAWrongCloudTypeAndInvalidOptions) {
  EXPECT_THROW(FindHandle(cv::Mat(4, 4, CV_32F, cv::Scalar(1)), Eigen::Vector3d::Zero()),
               std::invalid_argument);
  HandleOptions bad;
  bad.mean_shift.n_seeds = 0;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("n_seeds"), std::string::npos);
  EXPECT_THROW(
      FindHandle(cv::Mat(4, 4, CV_32FC3, cv::Scalar(1, 1, 1)), Eigen::Vector3d::Zero(), bad),
      std::invalid_argument);
  HandleOptions margin;
  margin.edge_margin_fraction = 0.7;
  EXPECT_FALSE(margin.IsValid(&why));
  EXPECT_TRUE(HandleOptions{}.IsValid(&why));
}

TEST(FindHandle, IgnoresAnInvalidBorderBandOfTheDepthMap) {
  const DoorScene scene = MakeDoorScene(DoorSceneParams{});
  cv::Mat depth = scene.RenderDepth();
  // A reconstruction that leaves 3 rows at the top and 2 at the bottom without an estimate.
  depth.rowRange(0, 3).setTo(NAN);
  depth.rowRange(depth.rows - 2, depth.rows).setTo(NAN);
  const cv::Mat points = DepthToPointsBase(depth, scene.camera, scene.T_base_camera);
  const HandleResult r = FindHandle(points, scene.T_base_camera.translation());
  ASSERT_TRUE(r.found()) << r.detail;
  EXPECT_GT(OrientedBoxIoU(scene.HandleTruth(), r.box), 0.8);
}

TEST(RenderHandleOverlay, DrawsTheImageAndBothViews) {
  const SceneRun run = Find(DoorSceneParams{});
  ASSERT_TRUE(run.result.found());
  const cv::Mat image = run.scene.RenderImage();
  const cv::Mat overlay = RenderHandleOverlay(image, run.scene.camera, run.scene.T_base_camera,
                                              run.points, run.result, run.scene.HandleTruth());
  EXPECT_EQ(overlay.type(), CV_8UC3);
  EXPECT_EQ(overlay.rows, image.rows);
  EXPECT_EQ(overlay.cols, image.cols + image.rows / 2);
  // Some pure estimate-red box pixels in the image part and in the views.
  cv::Mat red;
  cv::inRange(overlay, cv::Scalar(30, 30, 220), cv::Scalar(50, 50, 245), red);
  EXPECT_GT(cv::countNonZero(red.colRange(0, image.cols)), 100);
  EXPECT_GT(cv::countNonZero(red.colRange(image.cols, overlay.cols)), 100);
  EXPECT_THROW(RenderHandleOverlay(image(cv::Rect(0, 0, 10, 10)), run.scene.camera,
                                   run.scene.T_base_camera, run.points, run.result),
               std::invalid_argument);
}

}  // namespace
}  // namespace armeye
