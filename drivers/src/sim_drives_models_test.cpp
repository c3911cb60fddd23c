#include "sim_drives_models.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace armeye::sim {
namespace {

TEST(SimAxis, ReachesTheTargetWithinVelocityAndAccelerationLimits) {
  Axis a;
  a.max_velocity = 1000;
  a.max_acceleration = 4000;
  a.SetTarget(2000);
  double peak_v = 0, peak_a = 0, prev_v = 0;
  const double dt = 1e-3;
  int steps = 0;
  for (; steps < 5000 && !(a.position == a.target && a.Stopped()); ++steps) {
    a.Step(dt, true);
    peak_v = std::max(peak_v, std::abs(a.velocity));
    // The last step snaps onto the target from below a*dt of speed; every other one is limited.
    if (!a.Stopped()) peak_a = std::max(peak_a, std::abs(a.velocity - prev_v) / dt);
    prev_v = a.velocity;
  }
  EXPECT_EQ(a.position, 2000);
  EXPECT_LE(peak_v, 1000 + 1e-9);
  EXPECT_LE(peak_a, 4000 * 1.0001);
  // Trapezoid: 2000 counts at 1000 counts/s after 0.25 s ramps take 2.25 s.
  EXPECT_NEAR(steps * dt, 2.25, 0.05);
}

TEST(SimAxis, BrakeHoldsWhenTorqueIsOffAndLimitsClampTheTarget) {
  Axis a;
  a.velocity = 500;
  a.Step(1e-3, false);
  EXPECT_EQ(a.velocity, 0);
  EXPECT_EQ(a.target, a.position);
  a.min_position = -10;
  a.max_position = 10;
  EXPECT_TRUE(a.SetTarget(50));
  EXPECT_EQ(a.target, 10);
}

TEST(SimEncoder, QuantisesToWholeCountsAddsSeededNoiseAndFreezesWhenStuck) {
  std::mt19937_64 rng(3);
  Encoder e;
  EXPECT_EQ(e.Read(10.4, rng), 10);
  EXPECT_EQ(e.Read(-10.6, rng), -11);
  e.noise_counts = 2.0;
  double sum = 0, sum2 = 0;
  for (int i = 0; i < 2000; ++i) {
    const double v = e.Read(100.0, rng) - 100.0;
    sum += v;
    sum2 += v * v;
  }
  EXPECT_NEAR(sum / 2000, 0.0, 0.2);
  EXPECT_NEAR(std::sqrt(sum2 / 2000), std::sqrt(4.0 + 1.0 / 12), 0.2);  // noise + quantisation
  e.stuck = true;
  e.stuck_value = 77;
  EXPECT_EQ(e.Read(5000.0, rng), 77);
}

JointConfig Joint() {
  JointConfig j;
  j.name = "j";
  j.node_id = 5;
  j.counts_per_rev = 1000;
  j.gear_ratio = 10;
  j.min_rad = -1;
  j.max_rad = 1;
  j.max_velocity_rad_s = 1;
  j.max_acceleration_rad_s2 = 2;
  return j;
}

canopen::SdoResponse Exchange(CanopenDrive& d, const can::Frame& request) {
  std::mt19937_64 rng(1);
  std::vector<can::Frame> out;
  d.OnFrame(request, 0.0, rng, &out);
  canopen::SdoResponse r;
  std::uint8_t node = 0;
  EXPECT_EQ(out.size(), 1u);
  if (out.empty()) return r;
  EXPECT_TRUE(canopen::DecodeSdoResponse(out[0], &node, &r, nullptr));
  EXPECT_EQ(node, 5);
  return r;
}

TEST(SimCanopenDrive, AnswersSdoWithTheObjectDictionaryAndAbortCodes) {
  CanopenDrive d(Joint(), 0.0);
  using canopen::SdoResponse;
  SdoResponse r = Exchange(d, canopen::EncodeSdoUpload(5, 0x1000, 0));
  EXPECT_EQ(r.kind, SdoResponse::Kind::kUpload);
  EXPECT_EQ(r.value, 0x00020192u);
  r = Exchange(d, canopen::EncodeSdoUpload(5, 0x5000, 0));
  EXPECT_EQ(r.value, canopen::kSdoAbortNoObject);
  r = Exchange(d, canopen::EncodeSdoDownload(5, 0x607D, 9, 0, 4));
  EXPECT_EQ(r.value, canopen::kSdoAbortNoSubIndex);
  r = Exchange(d, canopen::EncodeSdoDownload(5, 0x6064, 0, 0, 4));
  EXPECT_EQ(r.value, canopen::kSdoAbortReadOnly);
  r = Exchange(d, canopen::EncodeSdoDownload(5, 0x6060, 0, 8, 2));
  EXPECT_EQ(r.value, canopen::kSdoAbortTypeLength);
  // Mapping entries only while the mapping is disabled, only mappable objects of that width.
  r = Exchange(d, canopen::EncodeSdoDownload(5, 0x1A00, 1, 0x60410010, 4));
  EXPECT_EQ(r.kind, SdoResponse::Kind::kDownload);
  r = Exchange(d, canopen::EncodeSdoDownload(5, 0x1A00, 2, 0x10170010, 4));
  EXPECT_EQ(r.value, canopen::kSdoAbortNotMappable);
  r = Exchange(d, canopen::EncodeSdoDownload(5, 0x1A00, 2, 0x60640010, 4));
  EXPECT_EQ(r.value, canopen::kSdoAbortNotMappable);  // 0x6064 is 32 bits
  can::Frame seg = canopen::EncodeSdoDownload(5, 0x1008, 0, 0, 4);
  seg.data[0] = 0x21;
  r = Exchange(d, seg);
  EXPECT_EQ(r.value, canopen::kSdoAbortCommandSpecifier);
}

TEST(SimCanopenDrive, SendsTheMappedTpdoOnSyncOnlyWhenOperational) {
  CanopenDrive d(Joint(), 0.0);
  std::mt19937_64 rng(1);
  std::vector<can::Frame> out;
  for (const can::Frame& f : {canopen::EncodeSdoDownload(5, 0x1A00, 1, 0x60410010, 4),
                              canopen::EncodeSdoDownload(5, 0x1A00, 2, 0x60640020, 4),
                              canopen::EncodeSdoDownload(5, 0x1A00, 0, 2, 1),
                              canopen::EncodeSdoDownload(5, 0x1800, 2, 1, 1)}) {
    d.OnFrame(f, 0, rng, &out);
  }
  out.clear();
  d.OnFrame(canopen::EncodeSync(), 0, rng, &out);
  EXPECT_TRUE(out.empty());  // pre-operational: no PDOs
  d.OnFrame(canopen::EncodeNmt(canopen::NmtCommand::kStart, 0), 0, rng, &out);
  d.OnFrame(canopen::EncodeSync(), 0, rng, &out);
  ASSERT_EQ(out.size(), 1u);
  canopen::DriveFeedback fb;
  std::uint8_t node = 0;
  ASSERT_TRUE(canopen::DecodeTpdo1(out[0], &node, &fb, nullptr));
  EXPECT_EQ(cia402::DecodeStatusword(fb.statusword), cia402::State::kNotReadyToSwitchOn);
  d.Step(0.001, 0.001, rng, &out);  // self-test done
  out.clear();
  d.OnFrame(canopen::EncodeSync(), 0, rng, &out);
  ASSERT_TRUE(canopen::DecodeTpdo1(out.at(0), &node, &fb, nullptr));
  EXPECT_EQ(cia402::DecodeStatusword(fb.statusword), cia402::State::kSwitchOnDisabled);
}

TEST(SimModbusServo, HoldsAndRaisesACommunicationFaultWhenTheMasterFallsSilent) {
  const modbus::RegisterMap map;
  ModbusServo servo(Joint(), map, 0.0);
  std::uint16_t table[16] = {};
  table[map.control_word] = modbus::kControlEnable;
  const std::int32_t far_counts = 5000;
  table[map.target] = static_cast<std::uint16_t>(far_counts >> 16);
  table[map.target + 1] = static_cast<std::uint16_t>(far_counts & 0xFFFF);
  servo.NoteTraffic();
  servo.ApplyCommand(table, 16);
  // Requests every 4 ms: it moves toward the target, enabled, no fault.
  for (int i = 0; i < 50; ++i) {
    servo.NoteTraffic();
    servo.Step(0.004, false);
  }
  EXPECT_TRUE(servo.torque_on());
  EXPECT_FALSE(servo.fault());
  const double moving_at = servo.axis().position;
  EXPECT_GT(moving_at, 0.0);
  // Silence longer than the watchdog: it holds where it is and reports the fault.
  for (int i = 0; i < 50; ++i) servo.Step(0.004, false);
  EXPECT_TRUE(servo.fault());
  EXPECT_FALSE(servo.torque_on());
  const double held_at = servo.axis().position;
  for (int i = 0; i < 50; ++i) servo.Step(0.004, false);
  EXPECT_NEAR(servo.axis().position, held_at, 1.0);
  EXPECT_LT(servo.axis().position, far_counts);
  std::uint16_t feedback[16] = {};
  std::mt19937_64 rng(1);
  servo.PublishFeedback(feedback, 16, rng);
  EXPECT_EQ(feedback[map.fault_code], ModbusServo::kCommLossFaultCode);
}

}  // namespace
}  // namespace armeye::sim
