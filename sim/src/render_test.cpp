#include "armeye/sim/render.hpp"

#include <cmath>
#include <cstring>
#include <thread>

#include <gtest/gtest.h>

#include "armeye/sim/scene.hpp"

namespace armeye::sim {
namespace {

PinholeCamera SmallCamera() {
  PinholeCamera c;
  c.width = 160;
  c.height = 120;
  c.fx = c.fy = 200.0;
  c.cx = 79.5;
  c.cy = 59.5;
  return c;
}

Primitive Part(Shape shape, const Eigen::Vector3d& size_m,
               const Eigen::Vector3d& position_m = Eigen::Vector3d::Zero(),
               const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity(), int material = 0) {
  Primitive p;
  p.shape = shape;
  p.size_m = size_m;
  p.T_object_part.linear() = R;
  p.T_object_part.translation() = position_m;
  p.material = material;
  return p;
}

Object Thing(const std::string& name, Role role, int label, std::vector<Primitive> parts,
             const Eigen::Vector3d& position_m = Eigen::Vector3d::Zero()) {
  Object o;
  o.name = name;
  o.role = role;
  o.label = label;
  o.parts = std::move(parts);
  o.T_base_object.translation() = position_m;
  return o;
}

// A scene with one matte material, one light and the small camera looking along +x from the
// origin (image right = -y, image down = -z).
Scene BaseScene() {
  Scene s;
  s.name = "test";
  s.materials.push_back(Material{});
  Material shiny;
  shiny.color = Eigen::Vector3d::Constant(0.5);
  shiny.specular = 1.0;
  shiny.shininess = 80.0;
  s.materials.push_back(shiny);
  s.lights.push_back({Eigen::Vector3d(0.0, 0.3, 0.5), 0.8, 1.0, true});
  s.sensor.camera = SmallCamera();
  s.trajectory.T_base_reference = LookAt({0, 0, 0}, {1, 0, 0});
  s.trajectory.direction_base = -Eigen::Vector3d::UnitY();
  return s;
}

Eigen::Matrix3d AxisToR(const Eigen::Vector3d& axis) {
  return Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis.normalized())
      .toRotationMatrix();
}

TEST(Render, DepthOfATiltedPlaneIsExact) {
  Scene s = BaseScene();
  const Eigen::Vector3d n = Eigen::Vector3d(-1.0, 0.3, 0.2).normalized();
  const Eigen::Vector3d p0(1.3, 0.1, -0.05);
  s.objects.push_back(Thing("wall", Role::kSupport, 0,
                            {Part(Shape::kPlane, Eigen::Vector3d::Zero(), p0, AxisToR(n))}));
  const PinholeCamera cam = SmallCamera();
  Eigen::Isometry3d T = LookAt({0.02, -0.03, 0.01}, {1.0, 0.05, -0.02});
  const RenderedView view = Render(s, cam, T);
  // Independent reference: the plane in the camera frame, n_C . X = d_C, X = z * (x, y, 1).
  const Eigen::Vector3d n_c = T.linear().transpose() * n;
  const double d_c = n.dot(p0 - T.translation());
  double worst_rel = 0.0;
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      const Eigen::Vector3d ray((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
      const double z = d_c / n_c.dot(ray);
      const float got = view.depth_m.at<float>(v, u);
      ASSERT_TRUE(std::isfinite(got)) << u << "," << v;
      worst_rel = std::max(worst_rel, std::abs(got - z) / z);
    }
  EXPECT_LT(worst_rel, 1e-7);  // float rounding of an exact double result
}

TEST(Render, LabelsMatchThePrimitives) {
  Scene s = BaseScene();
  s.objects.push_back(Thing("wall", Role::kSupport, 0,
                            {Part(Shape::kPlane, Eigen::Vector3d::Zero(), {2.0, 0, 0},
                                  AxisToR(-Eigen::Vector3d::UnitX()))}));
  const Eigen::Vector3d c_a(1.0, 0.12, 0.0), c_b(1.2, -0.15, 0.05);
  s.objects.push_back(Thing("a", Role::kObject, 3, {Part(Shape::kSphere, {0.06, 0, 0})}, c_a));
  s.objects.push_back(Thing("b", Role::kObject, 7, {Part(Shape::kSphere, {0.08, 0, 0})}, c_b));
  const PinholeCamera cam = SmallCamera();
  const Eigen::Isometry3d T = s.trajectory.T_base_reference;
  const RenderedView view = Render(s, cam, T);
  int mismatches = 0, count_a = 0, count_b = 0;
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      const Eigen::Vector3d ray =
          (T.linear() * cam.UnprojectRay({double(u), double(v)})).normalized();
      auto hits = [&](const Eigen::Vector3d& c, double r) {
        const Eigen::Vector3d w = c - T.translation();
        return (w - w.dot(ray) * ray).norm() < r;
      };
      const int expected = hits(c_a, 0.06) ? 3 : hits(c_b, 0.08) ? 7 : 0;
      const int got = view.labels.at<std::uint16_t>(v, u);
      mismatches += expected != got;
      count_a += got == 3;
      count_b += got == 7;
    }
  EXPECT_EQ(mismatches, 0);
  EXPECT_GT(count_a, 100);
  EXPECT_GT(count_b, 100);
}

TEST(Render, PixelsThatSeeNothingHaveNanDepthAndLabelZero) {
  Scene s = BaseScene();
  s.objects.push_back(
      Thing("ball", Role::kObject, 1, {Part(Shape::kSphere, {0.05, 0, 0})}, {1.0, 0.0, 0.0}));
  RenderOptions o;
  o.sensor_noise = false;
  const RenderedView view = Render(s, SmallCamera(), s.trajectory.T_base_reference, o);
  EXPECT_TRUE(std::isnan(view.depth_m.at<float>(0, 0)));
  EXPECT_EQ(view.labels.at<std::uint16_t>(0, 0), 0);
  EXPECT_EQ(view.image.at<std::uint8_t>(0, 0), 0);
  EXPECT_NEAR(view.depth_m.at<float>(60, 80), 0.95, 1e-3);
}

// Every primitive type: depth where the ray hits the centre of its visible face is known.
TEST(Render, EveryShapeIsHitAtItsFrontSurface) {
  struct Case {
    Shape shape;
    Eigen::Vector3d size;
    Eigen::Matrix3d R;
    double front_x;  // x of the surface point on the optical axis, shape centred at x = 1
  };
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  const std::vector<Case> cases = {
      {Shape::kBox, {0.1, 0.2, 0.2}, I, 0.95},
      {Shape::kSphere, {0.07, 0, 0}, I, 0.93},
      {Shape::kEllipsoid, {0.04, 0.1, 0.1}, I, 0.96},
      {Shape::kCylinder, {0.05, 0, 0.1}, AxisToR(Eigen::Vector3d::UnitX()), 0.95},
      {Shape::kCylinder, {0.05, 0, 0.3}, I, 0.95},
      {Shape::kCapsule, {0.03, 0, 0.1}, AxisToR(Eigen::Vector3d::UnitX()), 0.92},
      {Shape::kPlane, {0.2, 0.2, 0}, AxisToR(-Eigen::Vector3d::UnitX()), 1.0},
  };
  for (const Case& c : cases) {
    Scene s = BaseScene();
    s.objects.push_back(Thing("x", Role::kObject, 1, {Part(c.shape, c.size, {1, 0, 0}, c.R)}));
    PinholeCamera cam = SmallCamera();
    cam.cx = 80.0;
    cam.cy = 60.0;  // a pixel centre on the optical axis
    const RenderedView view = Render(s, cam, s.trajectory.T_base_reference);
    EXPECT_NEAR(view.depth_m.at<float>(60, 80), c.front_x, 1e-6) << static_cast<int>(c.shape);
    EXPECT_EQ(view.labels.at<std::uint16_t>(60, 80), 1);
  }
}

TEST(Render, IsDeterministicAcrossThreadCountsAndConcurrentCalls) {
  Scene s = BaseScene();
  s.seed = 99;
  s.materials[0].texture = Texture::kWood;
  s.projector.enabled = true;
  s.projector.T_base_projector = LookAt({0, 0.05, 0.05}, {1, 0, 0});
  s.objects.push_back(Thing("wall", Role::kSupport, 0,
                            {Part(Shape::kPlane, Eigen::Vector3d::Zero(), {1.2, 0, 0},
                                  AxisToR(-Eigen::Vector3d::UnitX()))}));
  s.objects.push_back(Thing(
      "ball", Role::kObject, 1,
      {Part(Shape::kSphere, {0.08, 0, 0}, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity(), 1)},
      {1.0, 0.05, 0.0}));
  const PinholeCamera cam = SmallCamera();
  const Eigen::Isometry3d T = s.trajectory.Pose(3);
  RenderOptions one;
  one.threads = 1;
  one.noise_seed = 5;
  one.want_image_without_pattern = true;
  RenderOptions two = one;
  two.threads = 2;
  const RenderedView a = Render(s, cam, T, one);
  RenderedView b, c;
  std::thread t1([&] { b = Render(s, cam, T, two); });
  std::thread t2([&] { c = Render(s, cam, T, two); });
  t1.join();
  t2.join();
  for (const RenderedView* x : {&b, &c}) {
    EXPECT_EQ(cv::norm(a.image, x->image, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(a.image_without_pattern, x->image_without_pattern, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(a.labels, x->labels, cv::NORM_INF), 0.0);
    EXPECT_EQ(std::memcmp(a.depth_m.data, x->depth_m.data, a.depth_m.total() * sizeof(float)), 0);
  }
  RenderOptions other = one;
  other.noise_seed = 6;
  const RenderedView d = Render(s, cam, T, other);
  EXPECT_GT(cv::norm(a.image, d.image, cv::NORM_L1), 0.0);  // new noise
  EXPECT_EQ(std::memcmp(a.depth_m.data, d.depth_m.data, a.depth_m.total() * sizeof(float)), 0);
}

TEST(RenderInto, ReusesTheBuffersOfThePreviousFrameAndGivesRendersBytes) {
  Scene s = BaseScene();
  s.materials[0].texture = Texture::kNoise;
  s.projector.enabled = true;
  s.projector.T_base_projector = LookAt({0, 0.05, 0.05}, {1, 0, 0});
  s.objects.push_back(Thing("wall", Role::kSupport, 0,
                            {Part(Shape::kPlane, Eigen::Vector3d::Zero(), {1.2, 0, 0},
                                  AxisToR(-Eigen::Vector3d::UnitX()))}));
  s.objects.push_back(Thing(
      "ball", Role::kObject, 1,
      {Part(Shape::kSphere, {0.08, 0, 0}, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity(), 1)},
      {1.0, 0.05, 0.0}));
  const PinholeCamera cam = SmallCamera();
  RenderOptions o;
  o.threads = 2;
  o.want_image_without_pattern = true;
  RenderedView view;
  RenderScratch scratch;
  RenderInto(s, cam, s.trajectory.Pose(0), o, &view, &scratch);
  const std::uint8_t* image_data = view.image.data;
  const std::uint8_t* depth_data = view.depth_m.data;
  // A second frame from elsewhere, with other noise, into the same memory.
  o.noise_seed = 3;
  const Eigen::Isometry3d T = s.trajectory.Pose(4);
  RenderInto(s, cam, T, o, &view, &scratch);
  EXPECT_EQ(view.image.data, image_data);
  EXPECT_EQ(view.depth_m.data, depth_data);
  const RenderedView fresh = Render(s, cam, T, o);
  EXPECT_EQ(cv::norm(fresh.image, view.image, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(fresh.image_without_pattern, view.image_without_pattern, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(fresh.labels, view.labels, cv::NORM_INF), 0.0);
  EXPECT_EQ(std::memcmp(fresh.depth_m.data, view.depth_m.data, fresh.depth_m.total() * 4), 0);
  // Not asked for any more: empty, as Render() leaves it.
  o.want_image_without_pattern = false;
  RenderInto(s, cam, T, o, &view, &scratch);
  EXPECT_TRUE(view.image_without_pattern.empty());
  EXPECT_THROW(RenderInto(s, cam, T, o, nullptr), std::invalid_argument);
}

TEST(Render, ProjectorAddsDotsThatTheAppearanceImageLacks) {
  Scene s = BaseScene();
  s.projector.enabled = true;
  s.projector.T_base_projector = LookAt({0, 0.05, 0.05}, {1, 0, 0});
  s.projector.resolution_px = 256;
  s.objects.push_back(Thing("wall", Role::kSupport, 0,
                            {Part(Shape::kPlane, Eigen::Vector3d::Zero(), {1.0, 0, 0},
                                  AxisToR(-Eigen::Vector3d::UnitX()))}));
  RenderOptions o;
  o.sensor_noise = false;
  o.want_image_without_pattern = true;
  const RenderedView with = Render(s, SmallCamera(), s.trajectory.T_base_reference, o);
  o.projector_on = false;
  o.want_image_without_pattern = false;
  const RenderedView off = Render(s, SmallCamera(), s.trajectory.T_base_reference, o);
  // Without noise the appearance image is exactly the projector-off image.
  EXPECT_EQ(cv::norm(with.image_without_pattern, off.image, cv::NORM_INF), 0.0);
  // The pattern adds strong local contrast to an untextured wall: mean |horizontal gradient|.
  auto contrast = [](const cv::Mat& img) {
    cv::Mat a, b, d;
    img(cv::Rect(1, 0, img.cols - 1, img.rows)).convertTo(a, CV_32F);
    img(cv::Rect(0, 0, img.cols - 1, img.rows)).convertTo(b, CV_32F);
    cv::absdiff(a, b, d);
    return cv::mean(d)[0];
  };
  EXPECT_LT(contrast(with.image_without_pattern), 1.5);
  EXPECT_GT(contrast(with.image), 8.0);
}

TEST(Render, SpecularHighlightMovesWithTheViewpoint) {
  Scene s = BaseScene();
  s.ambient = 0.1;
  s.sensor.noise_sigma = 0.0;
  s.sensor.exposure = 0.6;  // no saturated pixels: the maximum is the highlight's peak
  const Eigen::Vector3d c(1.0, 0.0, 0.0);
  const double r = 0.1;
  s.objects.push_back(Thing(
      "ball", Role::kObject, 1,
      {Part(Shape::kSphere, {r, 0, 0}, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity(), 1)},
      c));
  // The brightest surface point (base frame) as seen from a camera pose.
  auto highlight = [&](const Eigen::Isometry3d& T) {
    const RenderedView v = Render(s, SmallCamera(), T);
    cv::Point at;
    cv::minMaxLoc(v.image, nullptr, nullptr, nullptr, &at);
    return Eigen::Vector3d(
        T * SmallCamera().Unproject({double(at.x), double(at.y)}, v.depth_m.at<float>(at)));
  };
  const Eigen::Vector3d h0 = highlight(LookAt({0, 0.15, 0}, c));
  const Eigen::Vector3d h1 = highlight(LookAt({0, -0.15, 0}, c));
  EXPECT_NEAR((h0 - c).norm(), r, 2e-3);
  EXPECT_GT((h0 - h1).norm(), 0.01);  // the highlight slid over the surface
  EXPECT_GT(h0.y(), h1.y());          // toward the viewer's side
}

TEST(Render, ShadowsDarkenTheFloorUnderAnObject) {
  Scene s = BaseScene();
  s.lights = {{Eigen::Vector3d(1.0, 0.0, 1.0), 1.0, 1.0, true}};
  s.sensor.noise_sigma = 0.0;
  s.objects.push_back(Thing("floor", Role::kSupport, 0,
                            {Part(Shape::kPlane, Eigen::Vector3d::Zero(), {0, 0, -0.3})}));
  s.objects.push_back(
      Thing("box", Role::kObject, 1, {Part(Shape::kBox, {0.05, 0.05, 0.05}, {1.0, 0.08, 0.0})}));
  const Eigen::Isometry3d T = LookAt({0, 0, 0}, {1.0, 0.0, -0.3});
  const RenderedView v = Render(s, SmallCamera(), T);
  auto pixel_of = [&](const Eigen::Vector3d& p) {
    Eigen::Vector2d uv;
    EXPECT_TRUE(SmallCamera().Project(T.inverse() * p, &uv));
    return v.image.at<std::uint8_t>(static_cast<int>(std::lround(uv.y())),
                                    static_cast<int>(std::lround(uv.x())));
  };
  // The light is straight above (1, 0): the shadow of the box at (1, 0.08) falls right below it.
  // Compare with the floor point mirrored across the light (same irradiance when lit).
  const int shadowed = pixel_of({1.0, 0.08, -0.3});
  const int lit = pixel_of({1.0, -0.08, -0.3});
  EXPECT_LT(shadowed, lit - 40) << shadowed << " vs " << lit;
}

// --------------------------------------------------------------------------------------------
// Handle ground truth

Scene DoorScene(std::vector<Primitive> handle_parts) {
  Scene s = BaseScene();
  s.sensor.camera = SmallCamera();
  s.objects.push_back(
      Thing("door", Role::kDoor, 0, {Part(Shape::kBox, {0.04, 0.9, 2.0}, {0.52, 0.3, 0.0})}));
  s.objects.push_back(Thing("handle", Role::kHandle, 1, std::move(handle_parts), {0.5, 0, 0}));
  s.trajectory.T_base_reference = LookAt({0, 0.03, 0}, {0.5, 0.03, 0});
  return s;
}

TEST(HandleTruth, BoxOfALeverMatchesItsPrimitives) {
  const Eigen::Matrix3d along_x = AxisToR(Eigen::Vector3d::UnitX());
  // Hub: cylinder r 1 cm from the door (x = 0.5) to 4 cm in front; bar 10 x 1.8 cm, 1.2 cm deep.
  Scene s = DoorScene({Part(Shape::kCylinder, {0.01, 0, 0.04}, {-0.02, 0, 0}, along_x),
                       Part(Shape::kBox, {0.012, 0.1, 0.018}, {-0.046, 0.045, 0.0})});
  PinholeCamera cam = SmallCamera();
  cam.fx = cam.fy = 100.0;  // wide enough to see all of it
  const std::optional<HandleTruth> h = ComputeHandleTruth(s, cam, s.trajectory.T_base_reference);
  ASSERT_TRUE(h.has_value());
  ASSERT_TRUE(h->found);
  const OrientedBox& b = h->box;
  // Thesis 2.3: long axis horizontal in the door plane, normal toward the camera (-x).
  EXPECT_NEAR(std::abs(b.axes.row(0).dot(Eigen::RowVector3d(0, 1, 0))), 1.0, 1e-9);
  EXPECT_TRUE(b.axes.row(2).isApprox(Eigen::RowVector3d(-1, 0, 0), 1e-12));
  EXPECT_NEAR(b.axes.determinant(), 1.0, 1e-12);
  // y from -0.01 (hub) to 0.095 (bar end); z +-0.01 (hub); x from 0.448 to 0.5.
  EXPECT_NEAR(b.size_m.x(), 0.105, 1e-12);
  EXPECT_NEAR(b.size_m.y(), 0.02, 1e-12);
  EXPECT_NEAR(b.size_m.z(), 0.052, 1e-12);
  EXPECT_TRUE(b.center_m.isApprox(Eigen::Vector3d(0.474, 0.0425, 0.0), 1e-12))
      << b.center_m.transpose();
}

TEST(HandleTruth, RoundKnobTakesTheHorizontalAxisAsItsLongAxis) {
  const Eigen::Matrix3d along_x = AxisToR(Eigen::Vector3d::UnitX());
  Scene s = DoorScene({Part(Shape::kCylinder, {0.027, 0, 0.009}, {-0.0045, 0, 0}, along_x),
                       Part(Shape::kCylinder, {0.008, 0, 0.026}, {-0.022, 0, 0}, along_x),
                       Part(Shape::kSphere, {0.027, 0, 0}, {-0.057, 0, 0})});
  PinholeCamera cam = SmallCamera();
  cam.fx = cam.fy = 100.0;
  const HandleTruth h = *ComputeHandleTruth(s, cam, s.trajectory.T_base_reference);
  ASSERT_TRUE(h.found);
  // e_h = up x n with n = -x: (0, -1, 0).
  EXPECT_TRUE(h.box.axes.row(0).isApprox(Eigen::RowVector3d(0, -1, 0), 1e-12));
  EXPECT_NEAR(h.box.size_m.x(), 0.054, 1e-12);
  EXPECT_NEAR(h.box.size_m.y(), 0.054, 1e-12);
  EXPECT_NEAR(h.box.size_m.z(), 0.084, 1e-12);
}

TEST(HandleTruth, KeepsOnlyThePartInsideTheView) {
  Scene s = DoorScene({Part(Shape::kBox, {0.012, 0.1, 0.018}, {-0.006, 0.05, 0.0})});
  const PinholeCamera cam = SmallCamera();  // at 0.5 m it sees y in [-0.17, 0.23]: all of it
  const Eigen::Isometry3d full_view = LookAt({0, 0.03, 0}, {0.5, 0.03, 0});
  const HandleTruth full = *ComputeHandleTruth(s, cam, full_view);
  ASSERT_TRUE(full.found);
  EXPECT_NEAR(full.box.size_m.x(), 0.1, 1e-12);
  // Move the camera so that the image's left edge (+y) cuts the bar at y = 0.05 on the door.
  const double y_cam = 0.05 - 79.5 * 0.5 / 200.0;
  const Eigen::Isometry3d cut_view = LookAt({0, y_cam, 0}, {0.5, y_cam, 0});
  const HandleTruth cut = *ComputeHandleTruth(s, cam, cut_view);
  ASSERT_TRUE(cut.found);
  EXPECT_LT(cut.box.size_m.x(), 0.1 - 0.01);
  EXPECT_GT(cut.box.size_m.x(), 0.0);
  // Entirely out of view.
  const HandleTruth none = *ComputeHandleTruth(s, cam, LookAt({0, 1.0, 0}, {0.5, 1.0, 0}));
  EXPECT_FALSE(none.found);
}

TEST(RenderScan, BuildsTheTrajectoryWithGroundTruthForTheReference) {
  Scene s = DoorScene({Part(Shape::kSphere, {0.027, 0, 0}, {-0.03, 0, 0})});
  s.trajectory.count = 5;
  s.trajectory.reference = 2;
  s.projector.enabled = true;
  s.projector.T_base_projector = LookAt({0, 0.1, 0.1}, {0.5, 0, 0});
  ScanRenderOptions o;
  o.depth_unit_m = 0.0001;
  const Scan scan = RenderScan(s, o);
  std::string why;
  EXPECT_TRUE(scan.IsValid(&why)) << why;
  ASSERT_EQ(scan.frames.size(), 5u);
  EXPECT_EQ(scan.reference, 2);
  EXPECT_DOUBLE_EQ(scan.depth_unit_m, 0.0001);
  for (int i = 0; i < 5; ++i) {
    EXPECT_TRUE(scan.frames[i].T_base_camera.isApprox(s.trajectory.Pose(i)));
    EXPECT_FALSE(scan.frames[i].gt_depth_m.empty());
  }
  EXPECT_EQ(scan.gt.labels.type(), CV_16U);
  EXPECT_FALSE(scan.appearance.empty());
  ASSERT_TRUE(scan.gt.handle.has_value());
  EXPECT_TRUE(scan.gt.handle->found);
}

TEST(RenderOptions, RejectsNegativeThreadCounts) {
  RenderOptions o;
  o.threads = -1;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("threads"), std::string::npos);
  Scene s = BaseScene();
  EXPECT_THROW(Render(s, SmallCamera(), Eigen::Isometry3d::Identity(), o), std::invalid_argument);
}

}  // namespace
}  // namespace armeye::sim
