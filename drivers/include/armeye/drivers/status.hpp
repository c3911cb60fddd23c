// The result of one I/O step. Control and acquisition loops return a Status instead of
// throwing (a daemon must recover, not unwind); exceptions stay at start-up and in the CLI.
#pragma once

#include <string>
#include <utility>

namespace armeye {

class Status {
 public:
  Status() = default;
  static Status Ok() { return {}; }
  static Status Error(std::string message) { return Status(std::move(message)); }

  bool ok() const { return !failed_; }
  explicit operator bool() const { return ok(); }
  /// One line naming the device or input and the problem; empty when ok.
  const std::string& message() const { return message_; }

 private:
  explicit Status(std::string message) : failed_(true), message_(std::move(message)) {}
  bool failed_ = false;
  std::string message_;
};

}  // namespace armeye
