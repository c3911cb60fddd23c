#include "armeye/sim/scene.hpp"

#include <filesystem>
#include <stdexcept>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace armeye::sim {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const char* const kMinimal = R"(
materials:
  paint: {color: 0.8}
objects:
  - {name: wall, role: support, shape: plane, position_m: [1, 0, 0], axis: [-1, 0, 0], material: paint}
  - {name: ball, shape: sphere, radius_m: 0.05, position_m: [0.8, 0, 0], material: paint}
trajectory: {position_m: [0, 0, 0], look_at_m: [1, 0, 0]}
)";

std::string ErrorOf(const std::string& yaml) {
  try {
    ParseScene(yaml, "scene.yaml");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(SceneParser, AppliesTheThesisCameraAndTrajectoryDefaults) {
  const Scene s = ParseScene(kMinimal, "scene.yaml");
  EXPECT_EQ(s.sensor.camera.width, 656);
  EXPECT_EQ(s.sensor.camera.height, 491);
  EXPECT_DOUBLE_EQ(s.sensor.camera.fx, 1616.0);
  EXPECT_DOUBLE_EQ(s.sensor.camera.fy, 1616.0);
  EXPECT_FALSE(s.sensor.color);
  EXPECT_EQ(s.trajectory.count, 17);
  EXPECT_EQ(s.trajectory.reference, 8);
  const std::vector<Eigen::Isometry3d> poses = s.trajectory.Poses();
  ASSERT_EQ(poses.size(), 17u);
  for (std::size_t i = 1; i < poses.size(); ++i) {
    const Eigen::Vector3d step = poses[i].translation() - poses[i - 1].translation();
    EXPECT_NEAR(step.norm(), 0.01, 1e-12);
    EXPECT_NEAR(step.z(), 0.0, 1e-12);  // a horizontal line
    EXPECT_TRUE(poses[i].linear().isApprox(poses[0].linear()));
  }
  EXPECT_TRUE(poses[8].isApprox(s.trajectory.T_base_reference));
}

TEST(SceneParser, GivesLabelsInFileOrderAndBackgroundToSupports) {
  const Scene s = ParseScene(R"(
materials: {m: {color: 0.5}}
objects:
  - {name: table, role: support, shape: plane, material: m}
  - {name: a, shape: sphere, radius_m: 0.1, material: m}
  - {name: b, label: 1, shape: sphere, radius_m: 0.1, material: m}
  - {name: c, shape: sphere, radius_m: 0.1, material: m}
trajectory: {position_m: [0, 0, 1], look_at_m: [1, 0, 0]}
)",
                             "s.yaml");
  ASSERT_EQ(s.objects.size(), 4u);
  EXPECT_EQ(s.objects[0].label, 0);
  EXPECT_EQ(s.objects[1].label, 2);
  EXPECT_EQ(s.objects[2].label, 1);
  EXPECT_EQ(s.objects[3].label, 3);
}

TEST(SceneParser, ComposesObjectAndPartPoses) {
  const Scene s = ParseScene(R"(
materials: {m: {color: 0.5}}
objects:
  - name: lever
    position_m: [1, 2, 3]
    rpy_deg: [0, 0, 90]
    material: m
    parts:
      - {shape: box, size_m: [0.1, 0.02, 0.02], position_m: [0.05, 0, 0]}
trajectory: {position_m: [0, 0, 1], look_at_m: [1, 0, 0]}
)",
                             "s.yaml");
  const Object& o = s.objects.at(0);
  const Eigen::Vector3d tip =
      o.T_base_object * o.parts.at(0).T_object_part * Eigen::Vector3d::Zero();
  EXPECT_TRUE(tip.isApprox(Eigen::Vector3d(1.0, 2.05, 3.0), 1e-12)) << tip.transpose();
}

TEST(SceneParser, NamesFileAndKeyOfAnUnknownKey) {
  const std::string e = ErrorOf(R"(
materials: {m: {color: 0.5}}
objects:
  - {name: a, shape: sphere, radius_m: 0.1, colour: 3, material: m}
trajectory: {position_m: [0, 0, 1], look_at_m: [1, 0, 0]}
)");
  EXPECT_THAT(e, HasSubstr("scene.yaml: objects[0].colour: unknown key"));
  EXPECT_EQ(e.find('\n'), std::string::npos);
}

TEST(SceneParser, RejectsMissingSizesUnknownMaterialsAndBadValues) {
  EXPECT_THAT(ErrorOf(R"(
materials: {m: {color: 0.5}}
objects: [{shape: box, material: m}]
trajectory: {position_m: [0, 0, 1], look_at_m: [1, 0, 0]}
)"),
              HasSubstr("objects[0].size_m: missing"));
  EXPECT_THAT(ErrorOf(R"(
objects: [{shape: sphere, radius_m: 0.1, material: steel}]
trajectory: {position_m: [0, 0, 1], look_at_m: [1, 0, 0]}
)"),
              HasSubstr("objects[0].material: unknown material 'steel'"));
  EXPECT_THAT(ErrorOf(R"(
materials: {m: {color: 1.5}}
trajectory: {position_m: [0, 0, 1], look_at_m: [1, 0, 0]}
)"),
              HasSubstr("materials.m.color: colour values must be in [0, 1]"));
  EXPECT_THAT(ErrorOf(R"(
materials: {m: {texture: marble}}
trajectory: {position_m: [0, 0, 1], look_at_m: [1, 0, 0]}
)"),
              HasSubstr("materials.m.texture: unknown texture 'marble'"));
  EXPECT_THAT(ErrorOf("objects: []\n"), HasSubstr("trajectory: missing"));
  EXPECT_THAT(ErrorOf("trajectory: {position_m: [0, 0, 1], look_at_m: [0, 0, 0]}\n"),
              HasSubstr("trajectory.look_at_m: look_at: view direction is vertical"));
  EXPECT_THAT(ErrorOf("trajectory: {position_m: [0, 0, x], look_at_m: [1, 0, 0]}\n"),
              HasSubstr("trajectory.position_m[2]: expected a number, got 'x'"));
  EXPECT_THAT(ErrorOf("trajectory: {position_m: [0, 0, 1], look_at_m: [1, 0, 0], count: 3, "
                      "reference: 5}\n"),
              HasSubstr("trajectory.reference 5 is out of range for 3 frames"));
  EXPECT_THAT(ErrorOf("a: [1, 2\n"), HasSubstr("scene.yaml: invalid YAML"));
}

TEST(SceneParser, RefusesAHandleWithoutADoor) {
  EXPECT_THAT(ErrorOf(R"(
materials: {m: {color: 0.5}}
objects: [{role: handle, shape: sphere, radius_m: 0.03, material: m}]
trajectory: {position_m: [0, 0, 1], look_at_m: [1, 0, 1]}
)"),
              HasSubstr("a handle needs a door"));
}

TEST(SceneParser, LoadSceneFileNamesAMissingFile) {
  try {
    LoadSceneFile("/nonexistent/scene.yaml");
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/scene.yaml: cannot open"));
  }
}

TEST(LookAt, KeepsTheImageXAxisHorizontalAndYPointingDown) {
  const Eigen::Isometry3d T = LookAt({0, 0, 1.5}, {0.8, 0.3, 0.7});
  const Eigen::Matrix3d R = T.linear();
  EXPECT_TRUE((R.transpose() * R).isIdentity(1e-12));
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_NEAR(R.col(0).z(), 0.0, 1e-12);
  EXPECT_LT(R.col(1).z(), 0.0);
  EXPECT_TRUE(R.col(2).isApprox(Eigen::Vector3d(0.8, 0.3, -0.8).normalized()));
}

// The committed suites: the thesis' 21 door scenes plus partial views, and >= 30 tabletop scenes.
TEST(SceneSuites, EveryCommittedSceneParsesAndTheSuitesAreComplete) {
  const fs::path root = fs::path(ARMEYE_SOURCE_DIR) / "configs" / "scenes";
  int doors = 0, partial = 0, tabletop = 0;
  for (const auto& e : fs::directory_iterator(root / "door")) {
    if (e.path().extension() != ".yaml") continue;
    const Scene s = LoadSceneFile(e.path());
    ASSERT_NE(s.Handle(), nullptr) << e.path();
    ASSERT_NE(s.Door(), nullptr) << e.path();
    EXPECT_FALSE(s.projector.enabled) << e.path();
    const double distance_m = 0.5 - s.trajectory.T_base_reference.translation().x();
    EXPECT_GT(distance_m, 0.4) << e.path();
    EXPECT_LT(distance_m, 0.65) << e.path();
    (e.path().stem().string().rfind("partial", 0) == 0 ? partial : doors) += 1;
  }
  for (const auto& e : fs::directory_iterator(root / "tabletop")) {
    if (e.path().extension() != ".yaml") continue;
    const Scene s = LoadSceneFile(e.path());
    EXPECT_TRUE(s.projector.enabled) << e.path();
    EXPECT_EQ(s.Handle(), nullptr) << e.path();
    // Looking down at 30-60 degrees.
    const Eigen::Vector3d z = s.trajectory.T_base_reference.linear().col(2);
    const double down_deg = std::asin(-z.z()) * 180.0 / 3.14159265358979323846;
    EXPECT_GE(down_deg, 29.0) << e.path();
    EXPECT_LE(down_deg, 61.0) << e.path();
    ++tabletop;
  }
  EXPECT_EQ(doors, 21);
  EXPECT_GE(partial, 2);
  EXPECT_GE(tabletop, 30);
}

}  // namespace
}  // namespace armeye::sim
