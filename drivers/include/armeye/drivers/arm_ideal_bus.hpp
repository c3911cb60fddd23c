// An in-process JointBus with ideal drives (configuration `joints: {type: ideal}`), like
// ros2_control's mock_components::GenericSystem: each joint follows its commanded position
// under its velocity and acceleration limits, integrated in real time (CLOCK_MONOTONIC) at
// every Read. No encoder noise or quantisation, no bus. Used where no drives exist (first
// bring-up of the kinematics, unit tests) and as the fallback simulated robot.
//
// Faults can be injected (InjectFault) to test what the layers above do with them.
// Thread-safe (one mutex), although a JointBus is normally owned by one control thread.
#pragma once

#include <mutex>
#include <string>
#include <vector>

#include "armeye/drivers/joints.hpp"
#include "armeye/drivers/kinematics.hpp"

namespace armeye {

class IdealJointBus : public JointBus {
 public:
  /// names and limits in bus order; initial_rad (empty = all zero, clamped into the limits).
  IdealJointBus(std::vector<std::string> names, std::vector<JointLimits> limits,
                std::vector<double> initial_rad = {});

  std::size_t size() const override { return names_.size(); }
  const std::vector<std::string>& names() const override { return names_; }
  Status Open() override;
  Status Enable() override;
  Status Disable() override;
  Status ResetFaults() override;
  Status Read(std::vector<JointState>* states) override;
  Status Write(const std::vector<double>& target_position_rad) override;
  void Close() override;

  /// From now on joint `index` reports a fault with this text (Read returns an error) until
  /// ResetFaults. An empty text clears it.
  void InjectFault(std::size_t index, const std::string& text);
  /// From now on the joint's reported position stays where it is (the drive still moves).
  void FreezeEncoder(std::size_t index, bool frozen);
  /// The true positions (what an ideal encoder would show), rad.
  std::vector<double> TruePositions() const;

 private:
  void Integrate(std::int64_t now_ns);  // mu_ held

  mutable std::mutex mu_;
  std::vector<std::string> names_;
  std::vector<JointLimits> limits_;
  std::vector<double> q_, v_, v_meas_, target_, frozen_q_;
  std::vector<bool> frozen_;
  std::vector<std::string> fault_;
  bool open_ = false, enabled_ = false;
  std::int64_t last_ns_ = 0;
};

}  // namespace armeye
