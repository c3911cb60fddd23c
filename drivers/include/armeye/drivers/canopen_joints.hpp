// Joints on CANopen CiA 402 drives over a CanBus, as a JointBus.
//
// Open: NMT pre-operational, then per drive by expedited SDO: heartbeat producer time (0x1017),
// mode of operation 8 = cyclic synchronous position (0x6060, checked in 0x6061), software
// position limits (0x607D), maximum velocity and acceleration (0x607F, 0x60C5), RPDO1 =
// controlword + target (0x1600, synchronous), TPDO1 = statusword + position actual (0x1A00) and
// TPDO2 = velocity actual (0x1A01), both sent on every SYNC; then NMT start and the first
// heartbeats. Each cycle: Read sends SYNC and collects the TPDOs it triggers (waiting at most
// min(sync_period / 2, 2 ms)), Write sends the RPDOs the drives apply at the next SYNC.
//
// Faults (latched until ResetFaults): statusword fault bit, EMCY with a non-zero code, no
// heartbeat for heartbeat_timeout_ms, no TPDO for pdo_timeout_cycles SYNCs, an encoder that does
// not change while the joint should be moving, CAN bus-off. On a new fault the bus stops every
// drive on it (CiA 402 quick stop) and refuses targets until ResetFaults + Enable.
//
// Not thread-safe: one control thread owns it.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "armeye/drivers/can_bus.hpp"
#include "armeye/drivers/joints.hpp"
#include "armeye/drivers/joints_config.hpp"

namespace armeye {

class CanOpenJointBus final : public JointBus {
 public:
  /// `joints` are the CAN joints in the order they appear to the caller.
  CanOpenJointBus(std::unique_ptr<CanBus> bus, CanConfig config, std::vector<JointConfig> joints);
  ~CanOpenJointBus() override;

  std::size_t size() const override { return joints_.size(); }
  const std::vector<std::string>& names() const override { return names_; }
  Status Open() override;
  Status Enable() override;
  Status Disable() override;
  Status ResetFaults() override;
  Status Read(std::vector<JointState>* states) override;
  Status Write(const std::vector<double>& target_position_rad) override;
  void Close() override;

  /// Expedited SDO transfers (set-up and diagnostics; blocking up to sdo_timeout_ms).
  Status SdoWrite(std::size_t joint, std::uint16_t index, std::uint8_t subindex,
                  std::uint32_t value, std::uint8_t size);
  Status SdoRead(std::size_t joint, std::uint16_t index, std::uint8_t subindex,
                 std::uint32_t* value);
  const CanHealth health() const { return bus_->health(); }

 private:
  struct Node;
  Status Configure(std::size_t j);
  Status Cycle(std::vector<JointState>* states);
  void Dispatch(const can::Frame& f, std::int64_t stamp_ns);
  Status SendCommands();
  void StopAll(const std::string& reason);
  Status WaitForStates(int timeout_ms, bool want_enabled, std::vector<JointState>* states);
  std::string Label(std::size_t j) const;

  std::unique_ptr<CanBus> bus_;
  CanConfig config_;
  std::vector<JointConfig> joints_;
  std::vector<std::string> names_;
  std::vector<Node> nodes_;
  bool open_ = false;
  bool stopped_ = false;  ///< a fault stopped the drives; Write refuses until reset
  std::string stop_reason_;
  std::int64_t last_sync_ns_ = 0;
  std::int64_t opened_ns_ = 0;
};

}  // namespace armeye
