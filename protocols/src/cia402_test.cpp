#include "armeye/protocols/cia402.hpp"

#include <gtest/gtest.h>

namespace armeye::cia402 {
namespace {

TEST(Cia402Statusword, DecodesEveryStateOfTable30) {
  EXPECT_EQ(DecodeStatusword(0x0000), State::kNotReadyToSwitchOn);
  EXPECT_EQ(DecodeStatusword(0x0040), State::kSwitchOnDisabled);
  EXPECT_EQ(DecodeStatusword(0x0021), State::kReadyToSwitchOn);
  EXPECT_EQ(DecodeStatusword(0x0023), State::kSwitchedOn);
  EXPECT_EQ(DecodeStatusword(0x0027), State::kOperationEnabled);
  EXPECT_EQ(DecodeStatusword(0x0007), State::kQuickStopActive);
  EXPECT_EQ(DecodeStatusword(0x000F), State::kFaultReactionActive);
  EXPECT_EQ(DecodeStatusword(0x0008), State::kFault);
  // Bits outside the mask (voltage enabled, remote, target reached, CSP) do not matter.
  EXPECT_EQ(DecodeStatusword(0x1637), State::kOperationEnabled);
  EXPECT_EQ(DecodeStatusword(0x0250), State::kSwitchOnDisabled);
}

TEST(Cia402Controlword, DecodesEveryCommandOfTable28) {
  EXPECT_EQ(DecodeControlword(0x0006), Command::kShutdown);
  EXPECT_EQ(DecodeControlword(0x0007), Command::kSwitchOn);
  EXPECT_EQ(DecodeControlword(0x000F), Command::kEnableOperation);
  EXPECT_EQ(DecodeControlword(0x0000), Command::kDisableVoltage);
  EXPECT_EQ(DecodeControlword(0x000D), Command::kDisableVoltage);
  EXPECT_EQ(DecodeControlword(0x0002), Command::kQuickStop);
  EXPECT_EQ(DecodeControlword(0x000B), Command::kQuickStop);
  EXPECT_EQ(DecodeControlword(0x0080), Command::kFaultReset);
  EXPECT_EQ(DecodeControlword(0x010F), Command::kEnableOperation);  // halt bit is mode-specific
}

TEST(Cia402Drive, WalksThroughTheEnableSequenceAndStatuswords) {
  DriveStateMachine d;
  EXPECT_EQ(d.state(), State::kNotReadyToSwitchOn);
  d.Step();
  EXPECT_EQ(d.state(), State::kSwitchOnDisabled);
  EXPECT_EQ(d.Statusword(), 0x0240);
  EXPECT_TRUE(d.OnControlword(kCmdShutdown));
  EXPECT_EQ(d.state(), State::kReadyToSwitchOn);
  EXPECT_EQ(d.Statusword(), 0x0231);
  EXPECT_TRUE(d.OnControlword(kCmdSwitchOn));
  EXPECT_EQ(d.Statusword(), 0x0233);
  EXPECT_FALSE(d.TorqueOn());
  EXPECT_TRUE(d.OnControlword(kCmdEnableOperation));
  EXPECT_EQ(d.state(), State::kOperationEnabled);
  EXPECT_EQ(d.Statusword(kSwCspFollowing), 0x1237);
  EXPECT_TRUE(d.TorqueOn());
  EXPECT_FALSE(d.OnControlword(kCmdEnableOperation));  // repeated command keeps the state
}

TEST(Cia402Drive, LeavesOperationEnabledByEachTransition) {
  struct Case {
    std::uint16_t cw;
    State expected;
  };
  const Case cases[] = {{kCmdDisableOperation, State::kSwitchedOn},      // 5
                        {kCmdShutdown, State::kReadyToSwitchOn},         // 8
                        {kCmdDisableVoltage, State::kSwitchOnDisabled},  // 9
                        {kCmdQuickStop, State::kQuickStopActive}};       // 11
  for (const Case& c : cases) {
    DriveStateMachine d;
    d.Step();
    d.OnControlword(kCmdShutdown);
    d.OnControlword(kCmdEnableOperation);  // 3 + 4 in one command
    ASSERT_EQ(d.state(), State::kOperationEnabled);
    d.OnControlword(c.cw);
    EXPECT_EQ(d.state(), c.expected) << std::hex << c.cw;
  }
}

TEST(Cia402Drive, QuickStopCompletesToSwitchOnDisabledOnceStopped) {
  DriveStateMachine d;
  d.Step();
  d.OnControlword(kCmdShutdown);
  d.OnControlword(kCmdEnableOperation);
  d.OnControlword(kCmdQuickStop);
  d.Step(/*stopped=*/false);
  EXPECT_EQ(d.state(), State::kQuickStopActive);
  EXPECT_TRUE(d.TorqueOn());
  d.Step(/*stopped=*/true);
  EXPECT_EQ(d.state(), State::kSwitchOnDisabled);
}

TEST(Cia402Drive, FaultNeedsARisingEdgeOfBit7ToReset) {
  DriveStateMachine d;
  d.Step();
  d.OnControlword(kCmdShutdown);
  d.OnControlword(kCmdEnableOperation);
  d.RaiseFault();
  EXPECT_EQ(d.state(), State::kFaultReactionActive);
  EXPECT_EQ(d.Statusword() & 0x4F, 0x0F);
  d.Step();
  EXPECT_EQ(d.state(), State::kFault);
  EXPECT_EQ(d.Statusword(), 0x0208);
  EXPECT_FALSE(d.OnControlword(kCmdEnableOperation));  // ignored in fault
  EXPECT_TRUE(d.OnControlword(kCmdFaultReset));
  EXPECT_EQ(d.state(), State::kSwitchOnDisabled);
  d.RaiseFault();
  d.Step();
  EXPECT_FALSE(d.OnControlword(kCmdFaultReset));  // bit 7 still high from before: no edge
  EXPECT_FALSE(d.OnControlword(kCmdDisableVoltage));
  EXPECT_TRUE(d.OnControlword(kCmdFaultReset));
  EXPECT_EQ(d.state(), State::kSwitchOnDisabled);
}

TEST(Cia402Master, NextControlwordDrivesAnyStateToOperationEnabled) {
  for (State start : {State::kSwitchOnDisabled, State::kFault, State::kQuickStopActive,
                      State::kReadyToSwitchOn, State::kSwitchedOn}) {
    DriveStateMachine d;
    d.Step();
    if (start == State::kFault) {
      d.RaiseFault();
      d.Step();
    } else if (start != State::kSwitchOnDisabled) {
      d.OnControlword(kCmdShutdown);
      if (start != State::kReadyToSwitchOn) d.OnControlword(kCmdSwitchOn);
      if (start == State::kQuickStopActive) {
        d.OnControlword(kCmdEnableOperation);
        d.OnControlword(kCmdQuickStop);
      }
    }
    ASSERT_EQ(d.state(), start);
    std::uint16_t cw = kCmdFaultReset;  // worst case: bit 7 left high by an earlier reset
    bool enabled = false;
    int steps = 0;
    while (steps < 10) {
      cw = NextControlwordToEnable(DecodeStatusword(d.Statusword()), cw, &enabled);
      if (enabled) break;
      d.OnControlword(cw);
      ++steps;
    }
    EXPECT_TRUE(enabled) << ToString(start);
    EXPECT_LE(steps, 5) << ToString(start);
  }
}

}  // namespace
}  // namespace armeye::cia402
