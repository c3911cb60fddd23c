#include "armeye/drivers/joints_composite.hpp"

#include <stdexcept>

namespace armeye {
namespace {

void Merge(Status* result, const Status& s) {
  if (s) return;
  *result = *result ? s : Status::Error(result->message() + "; " + s.message());
}

}  // namespace

CompositeJointBus::CompositeJointBus(std::vector<Part> parts) : parts_(std::move(parts)) {
  std::size_t n = 0;
  for (const Part& p : parts_) n += p.bus->size();
  names_.assign(n, "");
  std::vector<bool> seen(n, false);
  for (const Part& p : parts_) {
    if (p.joint_index.size() != p.bus->size()) {
      throw std::invalid_argument("CompositeJointBus: joint_index does not match the part size");
    }
    for (std::size_t k = 0; k < p.joint_index.size(); ++k) {
      const std::size_t i = p.joint_index[k];
      if (i >= n || seen[i])
        throw std::invalid_argument("CompositeJointBus: joint_index is not a permutation");
      seen[i] = true;
      names_[i] = p.bus->names()[k];
    }
  }
  faulty_.assign(parts_.size(), false);
}

CompositeJointBus::~CompositeJointBus() {
  Close();
}

Status CompositeJointBus::Open() {
  Status r;
  for (Part& p : parts_) Merge(&r, p.bus->Open());
  return r;
}

Status CompositeJointBus::Enable() {
  Status r;
  for (Part& p : parts_) {
    Merge(&r, p.bus->Enable());
    if (!r) break;
  }
  if (!r) {
    Disable();  // never leave part of the arm powered
  } else {
    halted_.clear();
    faulty_.assign(parts_.size(), false);
  }
  return r;
}

Status CompositeJointBus::Disable() {
  // The parts that answer first: a part whose drives are gone can take its whole confirmation
  // timeout, and the others must not keep moving to their last setpoints meanwhile.
  Status r;
  for (int pass = 0; pass < 2; ++pass) {
    for (std::size_t i = 0; i < parts_.size(); ++i) {
      if (faulty_[i] == (pass == 1)) Merge(&r, parts_[i].bus->Disable());
    }
  }
  return r;
}

Status CompositeJointBus::ResetFaults() {
  Status r;
  for (Part& p : parts_) Merge(&r, p.bus->ResetFaults());
  return r;
}

void CompositeJointBus::Halt(const Status& why) {
  if (halted_.empty()) halted_ = why.message();
}

Status CompositeJointBus::Read(std::vector<JointState>* states) {
  states->assign(names_.size(), JointState{});
  Status r;
  std::vector<JointState> part_states;
  for (std::size_t i = 0; i < parts_.size(); ++i) {
    Part& p = parts_[i];
    const Status s = p.bus->Read(&part_states);
    for (std::size_t k = 0; k < part_states.size() && k < p.joint_index.size(); ++k) {
      (*states)[p.joint_index[k]] = part_states[k];
    }
    if (!s) faulty_[i] = true;
    Merge(&r, s);
  }
  if (!r) Halt(r);
  return r;
}

Status CompositeJointBus::Write(const std::vector<double>& target) {
  if (target.size() != names_.size()) {
    return Status::Error("joints: " + std::to_string(target.size()) + " targets for " +
                         std::to_string(names_.size()) + " joints");
  }
  if (!halted_.empty()) {
    return Status::Error("joints: halted after a fault (" + halted_ +
                         "): Disable, ResetFaults, then Enable");
  }
  Status r;
  std::vector<double> part_target;
  for (std::size_t i = 0; i < parts_.size(); ++i) {
    Part& p = parts_[i];
    part_target.clear();
    for (std::size_t k : p.joint_index) part_target.push_back(target[k]);
    const Status s = p.bus->Write(part_target);
    if (!s) faulty_[i] = true;
    Merge(&r, s);
  }
  if (!r) Halt(r);
  return r;
}

void CompositeJointBus::Close() {
  for (Part& p : parts_) p.bus->Close();
}

}  // namespace armeye
