// The virtual CAN bus: a hub on a Unix-domain SOCK_SEQPACKET socket relaying every 16-byte
// `struct can_frame` a member sends to every other member (like vcan with loopback off).
//
// Inputs/outputs: the hub binds `socket_path` (an existing stale socket file is replaced) and
// runs one relay thread until destroyed. Members connect with VirtualCanBus (via OpenCanBus
// "virtual:<path>"). Frames that are not 16 bytes or not valid are dropped and counted. A member
// that cannot keep up (its socket buffer full) loses frames, as on a real bus under overload;
// the hub never blocks on one member. Error frames (CAN_ERR_FLAG) a member sends are relayed
// too: a simulated controller announces bus-off or a restart with them, and every member reads
// them into its health() as a SocketCAN member would (a bus-off member refuses to send).
//
// Thread safety: the hub is internally synchronised; VirtualCanBus allows one sending and one
// receiving thread.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "armeye/drivers/can_bus.hpp"

namespace armeye {

class VirtualCanHub {
 public:
  /// Binds and listens on socket_path; Status names the path and the failing call.
  static Status Start(const std::string& socket_path, std::unique_ptr<VirtualCanHub>* hub);
  ~VirtualCanHub();
  VirtualCanHub(const VirtualCanHub&) = delete;
  VirtualCanHub& operator=(const VirtualCanHub&) = delete;

  const std::string& socket_path() const { return path_; }
  std::uint64_t relayed_frames() const { return relayed_.load(); }
  std::uint64_t dropped_frames() const { return dropped_.load(); }
  int members() const { return members_.load(); }
  /// Runs the relay thread SCHED_FIFO at `priority` (1..99). False when the system does not
  /// allow it (no CAP_SYS_NICE / rtprio limit); the hub keeps relaying either way.
  bool SetRealtimePriority(int priority);

 private:
  VirtualCanHub(std::string path, int listen_fd, int wake_fd);
  void Run();

  std::string path_;
  int listen_fd_ = -1;
  int wake_fd_ = -1;  ///< eventfd that stops the relay thread
  std::atomic<std::uint64_t> relayed_{0};
  std::atomic<std::uint64_t> dropped_{0};
  std::atomic<int> members_{0};
  std::thread thread_;
};

/// A member of a virtual bus. Prefer OpenCanBus("virtual:<path>").
class VirtualCanBus final : public CanBus {
 public:
  static Status Connect(const std::string& socket_path, std::unique_ptr<VirtualCanBus>* bus);
  ~VirtualCanBus() override;
  const std::string& name() const override { return name_; }
  Status Send(const can::Frame& frame) override;
  Status Receive(can::Frame* frame, std::int64_t* stamp_ns, bool* received,
                 int timeout_us) override;
  CanHealth health() const override;

 private:
  VirtualCanBus(std::string name, int fd) : name_(std::move(name)), fd_(fd) {}
  std::string name_;
  int fd_ = -1;
  std::atomic<std::uint64_t> rx_{0}, tx_{0};
  std::atomic<bool> link_down_{false};
  mutable std::mutex error_mu_;
  CanHealth errors_;  ///< from error frames: bus_off, error_passive, error_warning, last_error
};

}  // namespace armeye
