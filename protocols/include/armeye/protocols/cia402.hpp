// The CiA 402 (IEC 61800-7-201) power drive state machine: statusword decoding, controlword
// commands, the drive-side transitions and the master's next command toward "operation enabled".
//
// Inputs/outputs: statusword 0x6041 and controlword 0x6040 bit patterns. DecodeStatusword uses the
// masks of CiA 402 table 30; DriveStateMachine applies the transitions 0-15 of figure 25 as a
// drive does (the simulated drives use it; tests check it against the standard). Pure, no I/O.
// DriveStateMachine is not thread-safe; the free functions are.
#pragma once

#include <cstdint>
#include <string>

namespace armeye::cia402 {

enum class State {
  kNotReadyToSwitchOn,
  kSwitchOnDisabled,
  kReadyToSwitchOn,
  kSwitchedOn,
  kOperationEnabled,
  kQuickStopActive,
  kFaultReactionActive,
  kFault,
};
const char* ToString(State s);

// Statusword bits.
inline constexpr std::uint16_t kSwReadyToSwitchOn = 1u << 0;
inline constexpr std::uint16_t kSwSwitchedOn = 1u << 1;
inline constexpr std::uint16_t kSwOperationEnabled = 1u << 2;
inline constexpr std::uint16_t kSwFault = 1u << 3;
inline constexpr std::uint16_t kSwVoltageEnabled = 1u << 4;
inline constexpr std::uint16_t kSwQuickStop = 1u << 5;  ///< 1 = quick stop NOT active
inline constexpr std::uint16_t kSwSwitchOnDisabled = 1u << 6;
inline constexpr std::uint16_t kSwWarning = 1u << 7;
inline constexpr std::uint16_t kSwRemote = 1u << 9;
inline constexpr std::uint16_t kSwTargetReached = 1u << 10;
inline constexpr std::uint16_t kSwInternalLimit = 1u << 11;
inline constexpr std::uint16_t kSwCspFollowing = 1u << 12;  ///< CSP: drive follows the target
inline constexpr std::uint16_t kSwFollowingError = 1u << 13;

// Controlword bits and commands (table 28).
inline constexpr std::uint16_t kCwSwitchOn = 1u << 0;
inline constexpr std::uint16_t kCwEnableVoltage = 1u << 1;
inline constexpr std::uint16_t kCwQuickStop = 1u << 2;  ///< 0 = quick stop requested
inline constexpr std::uint16_t kCwEnableOperation = 1u << 3;
inline constexpr std::uint16_t kCwFaultReset = 1u << 7;  ///< rising edge resets a fault
inline constexpr std::uint16_t kCwHalt = 1u << 8;

inline constexpr std::uint16_t kCmdShutdown = 0x0006;
inline constexpr std::uint16_t kCmdSwitchOn = 0x0007;
inline constexpr std::uint16_t kCmdDisableVoltage = 0x0000;
inline constexpr std::uint16_t kCmdQuickStop = 0x0002;
inline constexpr std::uint16_t kCmdDisableOperation = 0x0007;
inline constexpr std::uint16_t kCmdEnableOperation = 0x000F;
inline constexpr std::uint16_t kCmdFaultReset = 0x0080;

/// State from a statusword (table 30 masks). Bits outside the masks are ignored.
State DecodeStatusword(std::uint16_t statusword);

enum class Command {
  kNone,  ///< a pattern that triggers no transition (e.g. reserved bits only)
  kShutdown,
  kSwitchOn,
  kDisableVoltage,
  kQuickStop,
  kDisableOperation,
  kEnableOperation,
  kFaultReset,  ///< only meaningful on a 0 -> 1 edge of bit 7
};
const char* ToString(Command c);
/// Command a controlword requests (table 28; bit 7 set is kFaultReset). 0bxxxx_0111 decodes as
/// kSwitchOn, which in operation enabled means "disable operation".
Command DecodeControlword(std::uint16_t controlword);

/// Master side: the controlword to send now to move a drive in `state` toward operation
/// enabled. `previous_controlword` is what was sent last: from kFault it returns 0x0000 first so
/// that the following 0x0080 is a rising edge. *enabled is set when the drive is already there.
std::uint16_t NextControlwordToEnable(State state, std::uint16_t previous_controlword,
                                      bool* enabled);

/// Drive side: the device state machine of figure 25 with automatic transitions 0/1 and 14.
class DriveStateMachine {
 public:
  /// Starts in kNotReadyToSwitchOn; the first Step() (self-test done) reaches kSwitchOnDisabled.
  DriveStateMachine() = default;
  State state() const { return state_; }
  /// Applies a received controlword; returns true when the state changed.
  bool OnControlword(std::uint16_t controlword);
  /// A fault was detected (any state): kFaultReactionActive, then kFault on the next Step().
  void RaiseFault();
  /// Automatic transitions: 1 (self-test done) and 14 (fault reaction completed). A quick
  /// stop completes with transition 12 once `stopped` (quick-stop option code 2 behaviour).
  void Step(bool stopped = true);
  /// Power stage on (motor torque applied): switched-on states with operation enabled or a quick
  /// stop / fault reaction being executed.
  bool TorqueOn() const;
  /// Statusword for the current state plus the mode-specific bits given.
  std::uint16_t Statusword(std::uint16_t extra_bits = 0) const;

 private:
  State state_ = State::kNotReadyToSwitchOn;
  std::uint16_t last_controlword_ = 0;
};

}  // namespace armeye::cia402
