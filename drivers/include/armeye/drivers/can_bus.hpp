// A CAN bus endpoint: send and receive classic CAN frames with receive timestamps and health.
//
// Implementations: SocketCAN raw sockets ("can0") and the virtual bus ("virtual:<socket path>"),
// a Unix-domain hub that relays every 16-byte `struct can_frame` to every other member, as vcan
// does, so processes on one machine (the simulated drives, the master) share one bus. Receive
// waits at most the given timeout (poll), so a control cycle never blocks longer than it asks.
//
// Thread safety: one CanBus per thread (Send and Receive may be called from two threads only if
// the implementation says so; both given here allow one sender and one receiver thread).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "armeye/drivers/status.hpp"
#include "armeye/protocols/can_frame.hpp"

namespace armeye {

/// Controller health from error frames (SocketCAN) or the link (virtual bus).
struct CanHealth {
  bool bus_off = false;
  bool error_passive = false;
  bool error_warning = false;
  std::uint64_t error_frames = 0;
  std::uint64_t rx_frames = 0;
  std::uint64_t tx_frames = 0;
  std::string last_error;  ///< description of the last error frame, empty if none

  /// Takes in one SocketCAN error frame (frame.error): counts it, records its description,
  /// sets bus-off / error-passive / warning, and clears them on a restart or back-to-active.
  void Apply(const can::Frame& error_frame);
};

class CanBus {
 public:
  virtual ~CanBus() = default;
  /// "can0" or "virtual:/run/armeye/can.sock" (what Open was given).
  virtual const std::string& name() const = 0;
  /// Queues one frame. Fails (naming the bus) when the frame is invalid, the bus is off or the
  /// link is down; never blocks longer than the kernel's send buffer takes (non-blocking send).
  virtual Status Send(const can::Frame& frame) = 0;
  /// Waits up to timeout_us (0 = poll once) for one frame. *received is false on timeout (Status
  /// ok). Error frames are folded into health() and also returned (frame->error set).
  /// *stamp_ns is CLOCK_MONOTONIC of reception (kernel timestamp where available).
  virtual Status Receive(can::Frame* frame, std::int64_t* stamp_ns, bool* received,
                         int timeout_us) = 0;
  virtual CanHealth health() const = 0;
};

/// Opens "virtual:<path>" (joins the hub at path) or a SocketCAN interface name. The Status
/// names the interface and the failing call, e.g. "can0: socket(PF_CAN): Address family not
/// supported by protocol".
Status OpenCanBus(const std::string& interface, std::unique_ptr<CanBus>* bus);

/// CLOCK_MONOTONIC in nanoseconds.
std::int64_t MonotonicNowNs();

}  // namespace armeye
