#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "armeye/drivers/arm.hpp"

namespace armeye {
namespace {

namespace fs = std::filesystem;

const fs::path kSimConfig = fs::path(ARMEYE_SOURCE_DIR) / "configs" / "sim.yaml";
const fs::path kExampleConfig = fs::path(ARMEYE_SOURCE_DIR) / "configs" / "robot.example.yaml";

std::string ReadText(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

/// configs/sim.yaml with one text replacement, written to a temporary file.
fs::path Variant(const std::string& from, const std::string& to) {
  std::string text = ReadText(kSimConfig);
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  const fs::path p =
      fs::temp_directory_path() / ("armeye_cfg_" + std::to_string(::getpid()) + "_" +
                                   std::to_string(std::hash<std::string>{}(from + to)) + ".yaml");
  std::ofstream(p) << text;
  return p;
}

std::string LoadError(const fs::path& p) {
  try {
    LoadRobotConfig(p, {});
  } catch (const std::runtime_error& e) {
    fs::remove(p);
    return e.what();
  }
  fs::remove(p);
  return "";
}

TEST(RobotConfig, SimConfigDescribesAFiveAxisArmThatReachesTheWholeScanLevel) {
  const RobotConfig c = LoadRobotConfig(kSimConfig, {});
  ASSERT_EQ(c.chain.size(), 5u);
  EXPECT_EQ(c.chain.names()[4], "wrist_roll");
  EXPECT_EQ(c.line.poses, 17);
  EXPECT_DOUBLE_EQ(c.line.spacing_m, 0.01);
  EXPECT_DOUBLE_EQ(c.control.rate_hz, 250.0);
  EXPECT_EQ(c.camera_type, RobotConfig::CameraType::kSim);
  EXPECT_TRUE(fs::path(c.scene_file).is_absolute() || c.scene_file.has_parent_path());
  // The ready posture is what the comment says: a level camera near the target.
  const Eigen::Isometry3d T_ready = c.chain.Forward(c.scanner.ik_seed_rad);
  EXPECT_LT((T_ready.translation() - c.target.T_base_camera.translation()).norm(), 0.02);
  EXPECT_NEAR(T_ready.linear().col(2).z(), 0.0, 0.02);  // optical axis horizontal
  // Every pose of the thesis' line is held exactly (position and orientation), inside the limits.
  const ScanPlan plan = PlanLineScan(c.target.T_base_camera, c.line);
  std::vector<double> q = c.scanner.ik_seed_rad;
  for (const Eigen::Isometry3d& T : plan.T_base_camera) {
    const IkResult r = c.chain.InverseKinematics(T, q, c.scanner.ik);
    ASSERT_EQ(r.mode, IkResult::Mode::kFullPose) << T.translation().transpose();
    std::string why;
    EXPECT_TRUE(c.chain.WithinLimits(r.q, &why)) << why;
    q = r.q;
  }
}

TEST(RobotConfig, ExampleConfigUsesV4l2WithItsCalibration) {
  const RobotConfig c = LoadRobotConfig(kExampleConfig, {});
  EXPECT_EQ(c.camera_type, RobotConfig::CameraType::kV4l2);
  EXPECT_EQ(c.v4l2.device, "/dev/video0");
  EXPECT_EQ(c.v4l2.calibration.width, 656);
  EXPECT_DOUBLE_EQ(c.v4l2.calibration.fx, 1616.0);
  EXPECT_EQ(c.control.realtime_priority, 50);
}

TEST(RobotConfig, OverridesReplaceSceneAndJoints) {
  RobotOverrides o;
  o.scene_file = "/tmp/other-scene.yaml";
  o.ideal_joints = false;
  const RobotConfig c = LoadRobotConfig(kSimConfig, o);
  EXPECT_EQ(c.scene_file, fs::path("/tmp/other-scene.yaml"));
  EXPECT_FALSE(c.ideal_joints);
}

TEST(RobotConfig, ProblemsNameTheFileAndTheKey) {
  std::string e = LoadError(Variant("joint: elbow,", "joint: elbo,"));
  EXPECT_NE(e.find("kinematics.chain[2].joint"), std::string::npos) << e;
  e = LoadError(Variant("spacing_m: 0.01", "spacing_m: 0.01\n  spaceing: 2"));
  EXPECT_NE(e.find("scanner.spaceing: unknown key"), std::string::npos) << e;
  e = LoadError(Variant("rate_hz: 250", "rate_hz: -5"));
  EXPECT_NE(e.find("control.rate_hz"), std::string::npos) << e;
  e = LoadError(Variant("T_flange_camera: {position_m: [0.03, 0.0, 0.06], rpy_deg: [90, 0, 90]}",
                        "T_flange_camera: [1, 2, 3]"));
  EXPECT_NE(e.find("camera.T_flange_camera"), std::string::npos) << e;
  e = LoadError(Variant("look_at_m: [1.0, 0.0, 0.33]", "look_at_m: [0.35, 0.0, 0.9]"));
  EXPECT_NE(e.find("scanner.target.look_at_m"), std::string::npos) << e;
  e = LoadError(Variant("type: sim", "type: usb"));
  EXPECT_NE(e.find("camera.type"), std::string::npos) << e;
  e = LoadError(Variant("max_rad: 1.7,", "max_rad: -1.8,"));
  EXPECT_NE(e.find("joints[1]"), std::string::npos) << e;
  e = LoadError(Variant("kinematics:", "kinematics: [oops\n"));
  EXPECT_NE(e.find("line "), std::string::npos) << e;
  e = LoadError("/nonexistent/robot.yaml");
  EXPECT_NE(e.find("/nonexistent/robot.yaml: cannot read"), std::string::npos) << e;
}

}  // namespace
}  // namespace armeye
