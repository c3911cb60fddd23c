#include "armeye/drivers/joints_config.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <numbers>

namespace armeye {
namespace {

using ::testing::Contains;
using ::testing::HasSubstr;

std::vector<std::string> ProblemsOf(const std::string& yaml) {
  try {
    LoadBusConfigFromString(yaml, "test.yaml");
  } catch (const ConfigError& e) {
    return e.problems();
  }
  return {};
}

const char* kGood = R"(
robot: {name: r}
joints:
  - {name: a, bus: can, node_id: 1, counts_per_rev: 4096, gear_ratio: 100, min_rad: -1, max_rad: 1,
     max_velocity_rad_s: 1, max_acceleration_rad_s2: 2}
  - {name: b, bus: modbus, unit_id: 3, counts_per_rev: 1000, min_rad: -1, max_rad: 1,
     max_velocity_rad_s: 1, max_acceleration_rad_s2: 2}
can: {interface: "virtual:/tmp/x.sock"}
modbus: {tcp: "127.0.0.1:1502", word_order: little}
daemon: {anything: [1, 2]}   # other areas' keys are allowed
)";

TEST(JointsConfig, ReadsTheShippedSimAndExampleConfigurations) {
  for (const char* name : {"sim.yaml", "robot.example.yaml"}) {
    const BusConfig c = LoadBusConfig(std::string(ARMEYE_SOURCE_DIR) + "/configs/" + name);
    ASSERT_EQ(c.joints.size(), 5u) << name;
    EXPECT_EQ(c.JointsOn(JointConfig::Bus::kCan), (std::vector<std::size_t>{0, 1, 2})) << name;
    EXPECT_EQ(c.JointsOn(JointConfig::Bus::kModbus), (std::vector<std::size_t>{3, 4})) << name;
    ASSERT_TRUE(c.can && c.modbus) << name;
    EXPECT_EQ(c.can->sync_period_us, 4000) << name;
  }
  const BusConfig sim = LoadBusConfig(std::string(ARMEYE_SOURCE_DIR) + "/configs/sim.yaml");
  EXPECT_TRUE(sim.simulation.spawn_drives);
  EXPECT_EQ(sim.can->interface.rfind("virtual:", 0), 0u);
  const BusConfig real =
      LoadBusConfig(std::string(ARMEYE_SOURCE_DIR) + "/configs/robot.example.yaml");
  EXPECT_EQ(real.can->interface, "can0");
  ASSERT_TRUE(real.modbus->rtu.has_value());
  EXPECT_EQ(real.modbus->rtu->device, "/dev/ttyUSB0");
}

TEST(JointsConfig, ParsesEveryBusKey) {
  const BusConfig c = LoadBusConfigFromString(kGood);
  EXPECT_EQ(c.robot_name, "r");
  EXPECT_EQ(c.joints[0].node_id, 1);
  EXPECT_EQ(c.joints[1].unit_id, 3);
  EXPECT_EQ(c.joints[1].gear_ratio, 1.0);
  EXPECT_EQ(c.modbus->registers.word_order, modbus::WordOrder::kLittle);
  std::string host;
  int port = 0;
  ASSERT_TRUE(c.modbus->SplitTcp(&host, &port));
  EXPECT_EQ(host, "127.0.0.1");
  EXPECT_EQ(port, 1502);
}

TEST(JointsConfig, ConvertsCountsAndRadiansWithGearRatioAndZeroOffset) {
  JointConfig j;
  j.counts_per_rev = 4096;
  j.gear_ratio = -100;
  j.zero_offset_counts = 1234;
  EXPECT_EQ(j.ToCounts(0.0), 1234);
  EXPECT_EQ(j.ToCounts(2 * std::numbers::pi), 1234 - 409600);  // one joint turn, reversed
  EXPECT_NEAR(j.ToRad(1234 + 4096 * 25), -std::numbers::pi / 2, 1e-12);
  for (double q : {-2.5, -0.001, 0.0, 0.7, 3.1}) {
    EXPECT_NEAR(j.ToRad(j.ToCounts(q)), q, 0.5 / std::abs(j.CountsPerRad()));
  }
  EXPECT_NEAR(j.RateToCounts(1.0), 409600 / (2 * std::numbers::pi), 1e-9);
  j.gear_ratio = 1e6;
  EXPECT_EQ(j.ToCounts(1e9), std::numeric_limits<std::int32_t>::max());  // saturates
}

TEST(JointsConfig, NamesEachProblemByItsKey) {
  const std::string bad = R"(
joints:
  - {name: a, bus: can, node_id: 0, counts_per_rev: -1, min_rad: 1, max_rad: -1,
     max_velocity_rad_s: 0, max_acceleration_rad_s2: 2, colour: red}
  - {name: a, bus: ethercat, counts_per_rev: 1, min_rad: 0, max_rad: 1,
     max_velocity_rad_s: 1, max_acceleration_rad_s2: x}
  - {name: c, bus: modbus, unit_id: 300, counts_per_rev: 1, min_rad: 0, max_rad: 1,
     max_velocity_rad_s: 1, max_acceleration_rad_s2: 1}
can: {interface: "can0", sync_period_us: 10, heartbeat_period_ms: 50, heartbeat_timeout_ms: 20}
modbus: {tcp: "localhost", word_order: middle, registers: {target: 0}}
simulation:
  scene: door.yaml
  drives: {faults: [{joint: zz, type: melt}]}
)";
  const std::vector<std::string> p = ProblemsOf(bad);
  EXPECT_THAT(p, Contains(HasSubstr("joints[0].colour: unknown key")));
  EXPECT_THAT(p, Contains(HasSubstr("joints[1].bus: must be can or modbus (got 'ethercat')")));
  EXPECT_THAT(p,
              Contains(HasSubstr("joints[1].max_acceleration_rad_s2: is not a number (got 'x')")));
  EXPECT_THAT(p, Contains(HasSubstr("modbus.word_order: must be big or little (got 'middle')")));
  EXPECT_THAT(p, Contains(HasSubstr("simulation.drives.faults[0].type: unknown fault 'melt'")));
  // Parse errors stop before the semantic checks; fix them and the rest shows up.
  const std::string semantic = R"(
joints:
  - {name: a, bus: can, node_id: 0, counts_per_rev: -1, min_rad: 1, max_rad: -1,
     max_velocity_rad_s: 0, max_acceleration_rad_s2: 2}
  - {name: a, bus: modbus, unit_id: 300, counts_per_rev: 1, min_rad: 0, max_rad: 1,
     max_velocity_rad_s: 1, max_acceleration_rad_s2: 1}
can: {interface: "can0", sync_period_us: 10, heartbeat_period_ms: 50, heartbeat_timeout_ms: 20}
modbus: {tcp: "localhost", registers: {target: 0}}
simulation: {drives: {faults: [{joint: zz, type: emcy}]}}
)";
  const std::vector<std::string> q = ProblemsOf(semantic);
  EXPECT_THAT(q, Contains(HasSubstr("joints[0].node_id: must be 1..127 (got 0)")));
  EXPECT_THAT(q, Contains(HasSubstr("joints[0].counts_per_rev: must be > 0")));
  EXPECT_THAT(q, Contains(HasSubstr("joints[0].min_rad: must be finite and below max_rad")));
  EXPECT_THAT(q, Contains(HasSubstr("joints[0].max_velocity_rad_s: must be > 0")));
  EXPECT_THAT(q, Contains(HasSubstr("joints[1].name: 'a' is used twice")));
  EXPECT_THAT(q, Contains(HasSubstr("joints[1].unit_id: must be 1..247 (got 300)")));
  EXPECT_THAT(q, Contains(HasSubstr("can.sync_period_us: must be 500..1000000")));
  EXPECT_THAT(q, Contains(HasSubstr("can.heartbeat_timeout_ms: must exceed heartbeat_period_ms")));
  EXPECT_THAT(q, Contains(HasSubstr("modbus.tcp: 'localhost' is not host:port")));
  EXPECT_THAT(q, Contains(HasSubstr("modbus.registers.control_word overlaps registers.target")));
  EXPECT_THAT(
      q, Contains(HasSubstr("simulation.drives.faults[0].joint: 'zz' is not a configured joint")));
  EXPECT_THAT(q,
              Contains(HasSubstr("simulation.drives.faults[0]: needs after_s >= 0 or on_signal")));
}

TEST(JointsConfig, ErrorTextPrefixesEveryProblemWithTheFile) {
  try {
    LoadBusConfigFromString("joints: []\n", "arm.yaml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "arm.yaml: joints: no joints configured");
  }
}

TEST(JointsConfig, ReportsYamlSyntaxWithTheLine) {
  try {
    LoadBusConfigFromString("joints:\n  - {name: a\n", "arm.yaml");
    FAIL() << "no error";
  } catch (const ConfigError&) {
    FAIL() << "syntax error reported as a key problem";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("arm.yaml: YAML error at line"));
  }
  EXPECT_THROW(LoadBusConfig("/nonexistent/arm.yaml"), std::runtime_error);
}

TEST(JointsConfig, EnvironmentOverridesTheEndpoints) {
  setenv("ARMEYE_CAN_INTERFACE", "virtual:/tmp/other.sock", 1);
  setenv("ARMEYE_MODBUS_TCP", "127.0.0.1:9999", 1);
  const BusConfig c = LoadBusConfigFromString(kGood);
  unsetenv("ARMEYE_CAN_INTERFACE");
  unsetenv("ARMEYE_MODBUS_TCP");
  EXPECT_EQ(c.can->interface, "virtual:/tmp/other.sock");
  EXPECT_EQ(c.modbus->tcp, "127.0.0.1:9999");
}

}  // namespace
}  // namespace armeye
