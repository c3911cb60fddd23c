// Classic CAN frames and their 16-byte wire form (Linux `struct can_frame`), plus the decoding of
// SocketCAN error frames.
//
// Inputs/outputs: a Frame is an 11- or 29-bit identifier, flags and up to 8 data bytes. The wire
// form is exactly what SocketCAN's raw sockets and the virtual bus carry: can_id as a
// little-endian u32 with the EFF/RTR/ERR flags in its top bits, the DLC, three padding bytes, then
// 8 data bytes. Pure functions, no I/O, thread-safe.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace armeye::can {

inline constexpr std::uint32_t kExtendedFlag = 0x80000000U;  ///< CAN_EFF_FLAG
inline constexpr std::uint32_t kRemoteFlag = 0x40000000U;    ///< CAN_RTR_FLAG
inline constexpr std::uint32_t kErrorFlag = 0x20000000U;     ///< CAN_ERR_FLAG
inline constexpr std::uint32_t kStandardMask = 0x7FFU;
inline constexpr std::uint32_t kExtendedMask = 0x1FFFFFFFU;
inline constexpr std::size_t kWireSize = 16;  ///< sizeof(struct can_frame)

struct Frame {
  std::uint32_t id = 0;   ///< 11-bit (standard) or 29-bit (extended), without flags
  bool extended = false;  ///< 29-bit identifier
  bool remote = false;    ///< remote transmission request
  bool error = false;     ///< SocketCAN error frame (id holds the CAN_ERR_* class bits)
  std::uint8_t dlc = 0;   ///< 0..8 data bytes
  std::array<std::uint8_t, 8> data{};

  bool operator==(const Frame&) const = default;
  /// Identifier in range for its format and dlc <= 8; a sentence in *error otherwise.
  bool IsValid(std::string* error) const;
};

using WireFrame = std::array<std::uint8_t, kWireSize>;

/// Frame -> 16 wire bytes. Bytes beyond dlc are sent as zero. Precondition: frame.IsValid().
WireFrame EncodeWire(const Frame& frame);

/// 16 wire bytes -> Frame. Returns false with a sentence in *error when size != 16, dlc > 8 or
/// a standard identifier has bits above 11 set.
bool DecodeWire(const std::uint8_t* bytes, std::size_t size, Frame* frame, std::string* error);

/// candump-style text: "181#0102AABB", "80#", "12345678#R", "ERR#...".
std::string ToString(const Frame& frame);

/// What a SocketCAN error frame (CAN_ERR_FLAG, linux/can/error.h) reports.
struct ErrorFrameInfo {
  bool tx_timeout = false;
  bool lost_arbitration = false;
  bool controller_problem = false;
  bool protocol_violation = false;
  bool transceiver_problem = false;
  bool no_ack = false;
  bool bus_off = false;
  bool bus_error = false;
  bool restarted = false;
  bool rx_overflow = false;
  bool tx_overflow = false;
  bool rx_warning = false;  ///< receive error counter reached 96
  bool tx_warning = false;
  bool rx_passive = false;  ///< receive error counter reached 128: error passive
  bool tx_passive = false;
  bool back_to_active = false;
  bool counters_valid = false;  ///< CAN_ERR_CNT: the counters below are meaningful
  std::uint8_t tx_error_count = 0;
  std::uint8_t rx_error_count = 0;

  bool error_passive() const { return rx_passive || tx_passive; }
  /// One line, e.g. "bus-off", "controller: tx error-passive (tec 130 rec 0)".
  std::string Describe() const;
};

/// Decodes an error frame (frame.error must be true; otherwise all fields stay false).
ErrorFrameInfo DecodeErrorFrame(const Frame& frame);

}  // namespace armeye::can
