#include "armeye/protocols/cia402.hpp"

namespace armeye::cia402 {

const char* ToString(State s) {
  switch (s) {
    case State::kNotReadyToSwitchOn:
      return "not ready to switch on";
    case State::kSwitchOnDisabled:
      return "switch on disabled";
    case State::kReadyToSwitchOn:
      return "ready to switch on";
    case State::kSwitchedOn:
      return "switched on";
    case State::kOperationEnabled:
      return "operation enabled";
    case State::kQuickStopActive:
      return "quick stop active";
    case State::kFaultReactionActive:
      return "fault reaction active";
    case State::kFault:
      return "fault";
  }
  return "unknown";
}

const char* ToString(Command c) {
  switch (c) {
    case Command::kNone:
      return "none";
    case Command::kShutdown:
      return "shutdown";
    case Command::kSwitchOn:
      return "switch on";
    case Command::kDisableVoltage:
      return "disable voltage";
    case Command::kQuickStop:
      return "quick stop";
    case Command::kDisableOperation:
      return "disable operation";
    case Command::kEnableOperation:
      return "enable operation";
    case Command::kFaultReset:
      return "fault reset";
  }
  return "unknown";
}

State DecodeStatusword(std::uint16_t sw) {
  if ((sw & 0x4F) == 0x00) return State::kNotReadyToSwitchOn;
  if ((sw & 0x4F) == 0x40) return State::kSwitchOnDisabled;
  if ((sw & 0x6F) == 0x21) return State::kReadyToSwitchOn;
  if ((sw & 0x6F) == 0x23) return State::kSwitchedOn;
  if ((sw & 0x6F) == 0x27) return State::kOperationEnabled;
  if ((sw & 0x6F) == 0x07) return State::kQuickStopActive;
  if ((sw & 0x4F) == 0x0F) return State::kFaultReactionActive;
  if ((sw & 0x4F) == 0x08) return State::kFault;
  // Patterns outside table 30 (e.g. fault bit with others set) are treated as a fault.
  return (sw & kSwFault) ? State::kFault : State::kNotReadyToSwitchOn;
}

Command DecodeControlword(std::uint16_t cw) {
  if (cw & kCwFaultReset) return Command::kFaultReset;
  if ((cw & 0x02) == 0) return Command::kDisableVoltage;      // 0bxxxx_xx0x
  if ((cw & 0x06) == 0x02) return Command::kQuickStop;        // 0bxxxx_x01x
  if ((cw & 0x07) == 0x06) return Command::kShutdown;         // 0bxxxx_x110
  if ((cw & 0x0F) == 0x07) return Command::kSwitchOn;         // 0bxxxx_0111 (= disable operation)
  if ((cw & 0x0F) == 0x0F) return Command::kEnableOperation;  // 0bxxxx_1111
  return Command::kNone;
}

std::uint16_t NextControlwordToEnable(State state, std::uint16_t previous, bool* enabled) {
  *enabled = false;
  switch (state) {
    case State::kFault:
      // Bit 7 acts on its rising edge: drop it first if it is still set.
      return (previous & kCwFaultReset) ? kCmdDisableVoltage : kCmdFaultReset;
    case State::kNotReadyToSwitchOn:
    case State::kFaultReactionActive:
    case State::kQuickStopActive:
      return kCmdDisableVoltage;
    case State::kSwitchOnDisabled:
      return kCmdShutdown;
    case State::kReadyToSwitchOn:
      return kCmdSwitchOn;
    case State::kSwitchedOn:
      return kCmdEnableOperation;
    case State::kOperationEnabled:
      *enabled = true;
      return kCmdEnableOperation;
  }
  return kCmdDisableVoltage;
}

bool DriveStateMachine::OnControlword(std::uint16_t cw) {
  const State before = state_;
  const bool reset_edge = (cw & kCwFaultReset) && !(last_controlword_ & kCwFaultReset);
  last_controlword_ = cw;
  const Command c = DecodeControlword(cw);
  switch (state_) {
    case State::kNotReadyToSwitchOn:
    case State::kFaultReactionActive:
      break;  // only automatic transitions leave these
    case State::kFault:
      if (reset_edge) state_ = State::kSwitchOnDisabled;  // 15
      break;
    case State::kSwitchOnDisabled:
      if (c == Command::kShutdown) state_ = State::kReadyToSwitchOn;  // 2
      break;
    case State::kReadyToSwitchOn:
      if (c == Command::kSwitchOn) state_ = State::kSwitchedOn;  // 3
      // 3 then 4: "switch on + enable operation" from ready to switch on.
      if (c == Command::kEnableOperation) state_ = State::kOperationEnabled;
      if (c == Command::kDisableVoltage || c == Command::kQuickStop) {
        state_ = State::kSwitchOnDisabled;  // 7
      }
      break;
    case State::kSwitchedOn:
      if (c == Command::kEnableOperation) state_ = State::kOperationEnabled;  // 4
      if (c == Command::kShutdown) state_ = State::kReadyToSwitchOn;          // 6
      if (c == Command::kDisableVoltage || c == Command::kQuickStop) {
        state_ = State::kSwitchOnDisabled;  // 10
      }
      break;
    case State::kOperationEnabled:
      // 0bxxxx_0111 is "switch on" elsewhere and "disable operation" here.
      if (c == Command::kSwitchOn || c == Command::kDisableOperation) {
        state_ = State::kSwitchedOn;  // 5
      }
      if (c == Command::kShutdown) state_ = State::kReadyToSwitchOn;         // 8
      if (c == Command::kDisableVoltage) state_ = State::kSwitchOnDisabled;  // 9
      if (c == Command::kQuickStop) state_ = State::kQuickStopActive;        // 11
      break;
    case State::kQuickStopActive:
      if (c == Command::kDisableVoltage) state_ = State::kSwitchOnDisabled;  // 12
      break;
  }
  return state_ != before;
}

void DriveStateMachine::RaiseFault() {
  if (state_ != State::kFault) state_ = State::kFaultReactionActive;  // 13
}

void DriveStateMachine::Step(bool stopped) {
  if (state_ == State::kNotReadyToSwitchOn)
    state_ = State::kSwitchOnDisabled;  // 1
  else if (state_ == State::kFaultReactionActive)
    state_ = State::kFault;  // 14
  else if (state_ == State::kQuickStopActive && stopped)
    state_ = State::kSwitchOnDisabled;  // 12
}

bool DriveStateMachine::TorqueOn() const {
  return state_ == State::kOperationEnabled || state_ == State::kQuickStopActive ||
         state_ == State::kFaultReactionActive;
}

std::uint16_t DriveStateMachine::Statusword(std::uint16_t extra) const {
  std::uint16_t sw = 0;
  switch (state_) {
    case State::kNotReadyToSwitchOn:
      sw = 0x0000;
      break;
    case State::kSwitchOnDisabled:
      sw = 0x0040;
      break;
    case State::kReadyToSwitchOn:
      sw = 0x0021 | kSwVoltageEnabled;
      break;
    case State::kSwitchedOn:
      sw = 0x0023 | kSwVoltageEnabled;
      break;
    case State::kOperationEnabled:
      sw = 0x0027 | kSwVoltageEnabled;
      break;
    case State::kQuickStopActive:
      sw = 0x0007 | kSwVoltageEnabled;
      break;
    case State::kFaultReactionActive:
      sw = 0x000F | kSwVoltageEnabled;
      break;
    case State::kFault:
      sw = 0x0008;
      break;
  }
  return static_cast<std::uint16_t>(sw | kSwRemote | extra);
}

}  // namespace armeye::cia402
