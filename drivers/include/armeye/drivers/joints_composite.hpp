// Several JointBuses seen as one (e.g. joints 1-3 on CAN, 4-5 on Modbus), in configuration order.
//
// Every call goes to every part; results are merged in joint order. A fault on any part halts
// the whole arm: from the Read or Write that found it, no part gets new targets (Write sends
// nothing and says why, so every drive holds its last setpoint), and the returned Status names
// the joint(s) at fault. The halt does not wait for the other parts to power down: the owner's
// safe stop (Disable, which the control loop calls in the same cycle) does that, after the fault
// was reported; Disable stops the parts that answer first, then the faulty ones. ResetFaults +
// Enable lift the halt. Not thread-safe.
#pragma once

#include <memory>
#include <vector>

#include "armeye/drivers/joints.hpp"

namespace armeye {

class CompositeJointBus final : public JointBus {
 public:
  /// `parts` with, for each part, the arm joint index of each of its joints (a permutation of
  /// 0..N-1 over all parts).
  struct Part {
    std::unique_ptr<JointBus> bus;
    std::vector<std::size_t> joint_index;
  };
  explicit CompositeJointBus(std::vector<Part> parts);
  ~CompositeJointBus() override;

  std::size_t size() const override { return names_.size(); }
  const std::vector<std::string>& names() const override { return names_; }
  Status Open() override;
  Status Enable() override;
  Status Disable() override;
  Status ResetFaults() override;
  Status Read(std::vector<JointState>* states) override;
  Status Write(const std::vector<double>& target_position_rad) override;
  void Close() override;

 private:
  void Halt(const Status& why);
  std::vector<Part> parts_;
  std::vector<std::string> names_;
  std::string halted_;        ///< the fault that halted the arm; empty while running
  std::vector<bool> faulty_;  ///< parts that failed a Read or Write since the last Enable
};

}  // namespace armeye
