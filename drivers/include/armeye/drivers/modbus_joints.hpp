// Joints on Modbus servos (libmodbus TCP or RTU), as a JointBus.
//
// Each joint is one unit; its registers are the configured RegisterMap (armeye's servo profile,
// modbus_registers.hpp). Read: per joint one read of the feedback span (status word, position,
// velocity, fault code) and, when configured, the e-stop discrete input. Write: per joint one
// write of control word + target (two when they are not adjacent). Every request waits at most
// modbus.timeout_ms and is retried modbus.retries times; a TCP connection that broke is
// re-opened on the next try. A unit that did not answer is not asked again until the next Read
// (the next control cycle): its fault is reported after one (retries + 1) x timeout_ms, however
// many requests (e-stop input, feedback, command, the safe stop) the cycle had for it.
//
// Faults (latched until ResetFaults): no answer after the retries, status word fault bit (with
// the fault code), e-stop input set, an encoder that does not change while the joint should be
// moving. On a new fault every reachable servo is commanded to quick stop (hold) and targets are
// refused until ResetFaults + Enable.
//
// Not thread-safe: one control thread owns it.
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "armeye/drivers/joints.hpp"
#include "armeye/drivers/joints_config.hpp"

namespace armeye {

class ModbusJointBus final : public JointBus {
 public:
  ModbusJointBus(ModbusConfig config, std::vector<JointConfig> joints);
  ~ModbusJointBus() override;

  std::size_t size() const override { return joints_.size(); }
  const std::vector<std::string>& names() const override { return names_; }
  Status Open() override;
  Status Enable() override;
  Status Disable() override;
  Status ResetFaults() override;
  Status Read(std::vector<JointState>* states) override;
  Status Write(const std::vector<double>& target_position_rad) override;
  void Close() override;

  /// "tcp 127.0.0.1:1502" or "rtu /dev/ttyUSB0 115200 8N1".
  const std::string& endpoint() const { return endpoint_; }

 private:
  struct Servo;
  Status Connect();
  void SetTimeout(int ms);
  /// One request with retries; `request` returns libmodbus' result (-1 = error).
  template <typename F>
  Status Transact(std::size_t joint, const char* what, F request);
  Status ReadServo(std::size_t j);
  Status WriteServo(std::size_t j, std::uint16_t control, std::int32_t target);
  Status ReadEstop(bool* pressed);
  void StopAll(const std::string& reason);
  std::string Label(std::size_t j) const;

  ModbusConfig config_;
  std::vector<JointConfig> joints_;
  std::vector<std::string> names_;
  std::vector<Servo> servos_;
  std::string endpoint_;
  void* ctx_ = nullptr;  ///< modbus_t*
  bool connected_ = false;
  bool open_ = false;
  bool stopped_ = false;
  std::string stop_reason_;
  bool estop_ = false;
  /// Units that did not answer since the cycle began (Read) or the operation began (Open,
  /// Enable, ResetFaults), with the failure: Transact refuses them without a request.
  std::vector<std::pair<int, std::string>> silent_units_;
};

}  // namespace armeye
