// SocketCAN raw-socket CAN bus (Linux): PF_CAN/SOCK_RAW/CAN_RAW bound to one interface, receive
// filters, error frames via CAN_RAW_ERR_FILTER (bus-off, error-passive, warnings, ACK errors...),
// kernel receive timestamps (SO_TIMESTAMPNS, converted to CLOCK_MONOTONIC) and poll timeouts.
//
// The system calls go through SocketCanApi so the set-up and the decoding can be tested without
// AF_CAN (this CI kernel has none); the default is the real kernel.
//
// Thread safety: one sending and one receiving thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "armeye/drivers/can_bus.hpp"

namespace armeye {

/// Accept frames with (id & mask) == (filter_id & mask); `extended` selects 29-bit frames.
struct CanIdFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;
  bool extended = false;
};

struct SocketCanOptions {
  std::vector<CanIdFilter> filters;  ///< empty = every frame
  /// CAN_ERR_* classes to receive as error frames (default: all, CAN_ERR_MASK).
  std::uint32_t error_mask = 0x1FFFFFFFU;
  bool timestamps = true;  ///< SO_TIMESTAMPNS
  bool IsValid(std::string* error) const;
};

/// The system calls SocketCanBus makes, one to one (errno set on failure as the kernel does).
class SocketCanApi {
 public:
  virtual ~SocketCanApi() = default;
  virtual int Socket(int domain, int type, int protocol) = 0;
  virtual int InterfaceIndex(int fd, const std::string& name) = 0;  ///< ioctl(SIOCGIFINDEX)
  virtual int SetSockOpt(int fd, int level, int name, const void* value, unsigned size) = 0;
  virtual int BindCan(int fd, int ifindex) = 0;
  virtual int Poll(int fd, int timeout_us) = 0;  ///< >0 readable, 0 timeout, <0 error
  /// recvmsg: fills the 16 frame bytes and, if present, the SO_TIMESTAMPNS realtime stamp.
  virtual long Receive(int fd, void* frame16, std::int64_t* realtime_stamp_ns) = 0;
  virtual long Send(int fd, const void* frame16) = 0;
  virtual int Close(int fd) = 0;
};
/// The real kernel.
std::shared_ptr<SocketCanApi> KernelSocketCanApi();

class SocketCanBus final : public CanBus {
 public:
  /// Opens `interface` (e.g. "can0"). Status names the interface and the failing call.
  static Status Open(const std::string& interface, const SocketCanOptions& options,
                     std::shared_ptr<SocketCanApi> api, std::unique_ptr<SocketCanBus>* bus);
  ~SocketCanBus() override;
  const std::string& name() const override { return name_; }
  Status Send(const can::Frame& frame) override;
  Status Receive(can::Frame* frame, std::int64_t* stamp_ns, bool* received,
                 int timeout_us) override;
  CanHealth health() const override { return health_; }

 private:
  SocketCanBus(std::string name, int fd, std::shared_ptr<SocketCanApi> api)
      : name_(std::move(name)), fd_(fd), api_(std::move(api)) {}
  std::string name_;
  int fd_ = -1;
  std::shared_ptr<SocketCanApi> api_;
  CanHealth health_;
};

}  // namespace armeye
