// The holding-register map of a Modbus servo joint and 32-bit values in two 16-bit registers.
//
// A servo is one Modbus unit (unit id = slave address). Its holding registers (addresses are
// 0-based PDU addresses, configurable) are: control word (u16), target position (i32, two
// registers), status word (u16), actual position (i32, two registers) and optionally actual
// velocity (i32 counts/s, two registers) and a fault code (u16). 32-bit values are split into
// words in the configured order: kBig = high word first (Modbus convention, "ABCD"), kLittle =
// low word first ("CDAB"); each word itself is big-endian on the wire, as Modbus requires.
// Control/status bits below define armeye's servo profile; the simulated servos implement it.
// Pure functions, no I/O, thread-safe.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace armeye::modbus {

enum class WordOrder { kBig, kLittle };
const char* ToString(WordOrder order);
/// "big" / "little"; false for anything else.
bool ParseWordOrder(const std::string& text, WordOrder* order);

/// Splits v into two registers in `order`.
void EncodeU32(std::uint32_t v, WordOrder order, std::uint16_t out[2]);
std::uint32_t DecodeU32(const std::uint16_t in[2], WordOrder order);
inline void EncodeI32(std::int32_t v, WordOrder order, std::uint16_t out[2]) {
  EncodeU32(static_cast<std::uint32_t>(v), order, out);
}
inline std::int32_t DecodeI32(const std::uint16_t in[2], WordOrder order) {
  return static_cast<std::int32_t>(DecodeU32(in, order));
}
/// Registers as Modbus sends them (each big-endian): the payload bytes of a 0x03/0x10 PDU.
std::vector<std::uint8_t> RegistersToBytes(const std::vector<std::uint16_t>& registers);

// Control word bits.
inline constexpr std::uint16_t kControlEnable = 1u << 0;      ///< servo on (holds the target)
inline constexpr std::uint16_t kControlFaultReset = 1u << 1;  ///< rising edge clears a fault
inline constexpr std::uint16_t kControlQuickStop = 1u << 2;   ///< decelerate and hold
// Status word bits.
inline constexpr std::uint16_t kStatusReady = 1u << 0;
inline constexpr std::uint16_t kStatusEnabled = 1u << 1;
inline constexpr std::uint16_t kStatusFault = 1u << 2;
inline constexpr std::uint16_t kStatusTargetReached = 1u << 3;
inline constexpr std::uint16_t kStatusMoving = 1u << 4;

/// Register addresses of one servo. -1 = register absent (only the optional ones).
struct RegisterMap {
  int control_word = 0;
  int target = 1;  ///< and target + 1
  int status_word = 3;
  int actual_position = 4;  ///< and actual_position + 1
  int actual_velocity = 6;  ///< and + 1; optional
  int fault_code = 8;       ///< optional
  WordOrder word_order = WordOrder::kBig;

  /// Addresses in 0..65535 (two-register values up to 65534), none overlapping. The sentence
  /// names the register, e.g. "registers.target overlaps registers.status_word".
  bool IsValid(std::string* error) const;
  /// Registers covering status word, actual position, velocity and fault code (one read).
  void FeedbackSpan(int* start, int* count) const;
};

struct ServoFeedback {
  std::uint16_t status_word = 0;
  std::int32_t position_counts = 0;
  std::int32_t velocity_counts_s = 0;  ///< 0 when the map has no velocity register
  std::uint16_t fault_code = 0;
  bool operator==(const ServoFeedback&) const = default;
};

/// Decodes the feedback from `regs` read starting at register `start` (FeedbackSpan). False
/// when the registers do not cover the map's feedback registers.
bool DecodeFeedback(const RegisterMap& map, int start, const std::vector<std::uint16_t>& regs,
                    ServoFeedback* feedback);
/// Encodes feedback into a register image of `count` registers starting at `start` (server side).
void EncodeFeedback(const RegisterMap& map, const ServoFeedback& feedback, int start,
                    std::vector<std::uint16_t>* regs);

/// One write of consecutive registers.
struct RegisterWrite {
  int start = 0;
  std::vector<std::uint16_t> values;
  bool operator==(const RegisterWrite&) const = default;
};
/// The writes that set control word and target: one block when they are adjacent
/// (control_word + 1 == target or target + 2 == control_word), else target first, then control.
std::vector<RegisterWrite> EncodeCommand(const RegisterMap& map, std::uint16_t control_word,
                                         std::int32_t target_counts);

}  // namespace armeye::modbus
