#include "armeye/protocols/modbus_registers.hpp"

#include <algorithm>
#include <utility>

namespace armeye::modbus {

const char* ToString(WordOrder order) {
  return order == WordOrder::kBig ? "big" : "little";
}

bool ParseWordOrder(const std::string& text, WordOrder* order) {
  if (text == "big") {
    *order = WordOrder::kBig;
  } else if (text == "little") {
    *order = WordOrder::kLittle;
  } else {
    return false;
  }
  return true;
}

void EncodeU32(std::uint32_t v, WordOrder order, std::uint16_t out[2]) {
  const auto hi = static_cast<std::uint16_t>(v >> 16);
  const auto lo = static_cast<std::uint16_t>(v & 0xFFFF);
  out[0] = order == WordOrder::kBig ? hi : lo;
  out[1] = order == WordOrder::kBig ? lo : hi;
}

std::uint32_t DecodeU32(const std::uint16_t in[2], WordOrder order) {
  const std::uint32_t hi = order == WordOrder::kBig ? in[0] : in[1];
  const std::uint32_t lo = order == WordOrder::kBig ? in[1] : in[0];
  return (hi << 16) | lo;
}

std::vector<std::uint8_t> RegistersToBytes(const std::vector<std::uint16_t>& registers) {
  std::vector<std::uint8_t> bytes;
  bytes.reserve(registers.size() * 2);
  for (std::uint16_t r : registers) {
    bytes.push_back(static_cast<std::uint8_t>(r >> 8));
    bytes.push_back(static_cast<std::uint8_t>(r & 0xFF));
  }
  return bytes;
}

bool RegisterMap::IsValid(std::string* error) const {
  struct Reg {
    const char* name;
    int at;
    int width;
    bool optional;
  };
  const Reg regs[] = {
      {"control_word", control_word, 1, false},      {"target", target, 2, false},
      {"status_word", status_word, 1, false},        {"actual_position", actual_position, 2, false},
      {"actual_velocity", actual_velocity, 2, true}, {"fault_code", fault_code, 1, true}};
  auto fail = [&](const std::string& s) {
    if (error) *error = s;
    return false;
  };
  for (const Reg& r : regs) {
    if (r.optional && r.at == -1) continue;
    if (r.at < 0 || r.at + r.width - 1 > 65535) {
      return fail(std::string("registers.") + r.name + " = " + std::to_string(r.at) +
                  " is outside 0.." + std::to_string(65536 - r.width));
    }
  }
  for (std::size_t i = 0; i < std::size(regs); ++i) {
    for (std::size_t j = i + 1; j < std::size(regs); ++j) {
      const Reg& a = regs[i];
      const Reg& b = regs[j];
      if (a.at == -1 || b.at == -1) continue;
      if (a.at < b.at + b.width && b.at < a.at + a.width) {
        return fail(std::string("registers.") + a.name + " overlaps registers." + b.name);
      }
    }
  }
  int start = 0, count = 0;
  FeedbackSpan(&start, &count);
  if (count > 125) {
    return fail("registers: status_word..fault_code span " + std::to_string(count) +
                " registers, more than one Modbus read (125)");
  }
  return true;
}

void RegisterMap::FeedbackSpan(int* start, int* count) const {
  int lo = std::min(status_word, actual_position);
  int hi = std::max(status_word, actual_position + 1);
  if (actual_velocity >= 0) {
    lo = std::min(lo, actual_velocity);
    hi = std::max(hi, actual_velocity + 1);
  }
  if (fault_code >= 0) {
    lo = std::min(lo, fault_code);
    hi = std::max(hi, fault_code);
  }
  *start = lo;
  *count = hi - lo + 1;
}

bool DecodeFeedback(const RegisterMap& map, int start, const std::vector<std::uint16_t>& regs,
                    ServoFeedback* fb) {
  const int n = static_cast<int>(regs.size());
  auto covered = [&](int at, int width) { return at >= start && at + width <= start + n; };
  if (!covered(map.status_word, 1) || !covered(map.actual_position, 2)) return false;
  if (map.actual_velocity >= 0 && !covered(map.actual_velocity, 2)) return false;
  if (map.fault_code >= 0 && !covered(map.fault_code, 1)) return false;
  ServoFeedback f;
  f.status_word = regs[map.status_word - start];
  f.position_counts = DecodeI32(&regs[map.actual_position - start], map.word_order);
  if (map.actual_velocity >= 0) {
    f.velocity_counts_s = DecodeI32(&regs[map.actual_velocity - start], map.word_order);
  }
  if (map.fault_code >= 0) f.fault_code = regs[map.fault_code - start];
  *fb = f;
  return true;
}

void EncodeFeedback(const RegisterMap& map, const ServoFeedback& fb, int start,
                    std::vector<std::uint16_t>* regs) {
  auto put = [&](int at, int width) -> std::uint16_t* {
    if (at < start || at + width > start + static_cast<int>(regs->size())) return nullptr;
    return &(*regs)[at - start];
  };
  if (auto* p = put(map.status_word, 1)) *p = fb.status_word;
  if (auto* p = put(map.actual_position, 2)) EncodeI32(fb.position_counts, map.word_order, p);
  if (map.actual_velocity >= 0) {
    if (auto* p = put(map.actual_velocity, 2)) EncodeI32(fb.velocity_counts_s, map.word_order, p);
  }
  if (map.fault_code >= 0) {
    if (auto* p = put(map.fault_code, 1)) *p = fb.fault_code;
  }
}

std::vector<RegisterWrite> EncodeCommand(const RegisterMap& map, std::uint16_t control_word,
                                         std::int32_t target_counts) {
  std::uint16_t t[2];
  EncodeI32(target_counts, map.word_order, t);
  if (map.control_word + 1 == map.target) {
    return {{map.control_word, {control_word, t[0], t[1]}}};
  }
  if (map.target + 2 == map.control_word) {
    return {{map.target, {t[0], t[1], control_word}}};
  }
  return {{map.target, {t[0], t[1]}}, {map.control_word, {control_word}}};
}

}  // namespace armeye::modbus
