#include "armeye/protocols/can_frame.hpp"

#include <linux/can/error.h>

#include <cstdio>
#include <sstream>

namespace armeye::can {

bool Frame::IsValid(std::string* error) const {
  if (dlc > 8) {
    if (error) *error = "CAN frame dlc " + std::to_string(dlc) + " > 8";
    return false;
  }
  // Error frames carry CAN_ERR_* class bits (up to 29) in the identifier, whatever the format.
  const std::uint32_t mask = extended || this->error ? kExtendedMask : kStandardMask;
  if ((id & ~mask) != 0) {
    if (!error) return false;
    char buf[80];
    std::snprintf(buf, sizeof buf, "CAN identifier 0x%X does not fit a %s frame", id,
                  extended ? "29-bit" : "11-bit");
    *error = buf;
    return false;
  }
  return true;
}

WireFrame EncodeWire(const Frame& frame) {
  WireFrame w{};
  std::uint32_t can_id = frame.id & (frame.extended ? kExtendedMask : kStandardMask);
  if (frame.error) can_id = (frame.id & kExtendedMask) | kErrorFlag;
  if (frame.extended) can_id |= kExtendedFlag;
  if (frame.remote) can_id |= kRemoteFlag;
  for (int i = 0; i < 4; ++i) w[i] = static_cast<std::uint8_t>(can_id >> (8 * i));
  const std::uint8_t dlc = frame.dlc > 8 ? 8 : frame.dlc;
  w[4] = dlc;
  for (int i = 0; i < dlc; ++i) w[8 + i] = frame.data[i];
  return w;
}

bool DecodeWire(const std::uint8_t* bytes, std::size_t size, Frame* frame, std::string* error) {
  if (size != kWireSize) {
    if (error) *error = "CAN wire frame of " + std::to_string(size) + " bytes (expected 16)";
    return false;
  }
  std::uint32_t can_id = 0;
  for (int i = 0; i < 4; ++i) can_id |= static_cast<std::uint32_t>(bytes[i]) << (8 * i);
  Frame f;
  f.extended = (can_id & kExtendedFlag) != 0;
  f.remote = (can_id & kRemoteFlag) != 0;
  f.error = (can_id & kErrorFlag) != 0;
  f.id = can_id & kExtendedMask;
  f.dlc = bytes[4];
  if (f.dlc > 8) {
    if (error) *error = "CAN wire frame with dlc " + std::to_string(f.dlc) + " > 8";
    return false;
  }
  if (!f.extended && !f.error && (f.id & ~kStandardMask) != 0) {
    if (error) *error = "CAN wire frame: standard identifier with bits above 11 set";
    return false;
  }
  for (int i = 0; i < f.dlc; ++i) f.data[i] = bytes[8 + i];
  *frame = f;
  return true;
}

std::string ToString(const Frame& frame) {
  char buf[64];
  int n = 0;
  if (frame.error) {
    n = std::snprintf(buf, sizeof buf, "ERR%08X#", frame.id);
  } else if (frame.extended) {
    n = std::snprintf(buf, sizeof buf, "%08X#", frame.id);
  } else {
    n = std::snprintf(buf, sizeof buf, "%03X#", frame.id);
  }
  std::string s(buf, n);
  if (frame.remote) return s + "R";
  for (int i = 0; i < frame.dlc && i < 8; ++i) {
    std::snprintf(buf, sizeof buf, "%02X", frame.data[i]);
    s += buf;
  }
  return s;
}

ErrorFrameInfo DecodeErrorFrame(const Frame& frame) {
  ErrorFrameInfo e;
  if (!frame.error) return e;
  const std::uint32_t c = frame.id;
  e.tx_timeout = c & CAN_ERR_TX_TIMEOUT;
  e.lost_arbitration = c & CAN_ERR_LOSTARB;
  e.controller_problem = c & CAN_ERR_CRTL;
  e.protocol_violation = c & CAN_ERR_PROT;
  e.transceiver_problem = c & CAN_ERR_TRX;
  e.no_ack = c & CAN_ERR_ACK;
  e.bus_off = c & CAN_ERR_BUSOFF;
  e.bus_error = c & CAN_ERR_BUSERROR;
  e.restarted = c & CAN_ERR_RESTARTED;
  if (e.controller_problem && frame.dlc >= 2) {
    const std::uint8_t d = frame.data[1];
    e.rx_overflow = d & CAN_ERR_CRTL_RX_OVERFLOW;
    e.tx_overflow = d & CAN_ERR_CRTL_TX_OVERFLOW;
    e.rx_warning = d & CAN_ERR_CRTL_RX_WARNING;
    e.tx_warning = d & CAN_ERR_CRTL_TX_WARNING;
    e.rx_passive = d & CAN_ERR_CRTL_RX_PASSIVE;
    e.tx_passive = d & CAN_ERR_CRTL_TX_PASSIVE;
    e.back_to_active = d & CAN_ERR_CRTL_ACTIVE;
  }
  // CAN_ERR_CNT (0x200, Linux >= 5.17) says data[6], data[7] hold the error counters; older
  // kernels fill them for controller problems as well.
  e.counters_valid = (c & 0x200U) != 0 || e.controller_problem;
  if (e.counters_valid && frame.dlc >= 8) {
    e.tx_error_count = frame.data[6];
    e.rx_error_count = frame.data[7];
  }
  return e;
}

std::string ErrorFrameInfo::Describe() const {
  std::ostringstream s;
  const char* sep = "";
  auto add = [&](bool on, const char* what) {
    if (!on) return;
    s << sep << what;
    sep = ", ";
  };
  add(bus_off, "bus-off");
  add(tx_passive, "tx error-passive");
  add(rx_passive, "rx error-passive");
  add(tx_warning, "tx error-warning");
  add(rx_warning, "rx error-warning");
  add(rx_overflow, "rx overflow");
  add(tx_overflow, "tx overflow");
  add(back_to_active, "back to error-active");
  add(tx_timeout, "tx timeout");
  add(lost_arbitration, "lost arbitration");
  add(protocol_violation, "protocol violation");
  add(transceiver_problem, "transceiver problem");
  add(no_ack, "no ACK on transmission");
  add(bus_error, "bus error");
  add(restarted, "controller restarted");
  if (*sep == '\0') s << "controller problem";
  if (counters_valid) {
    s << " (tec " << int(tx_error_count) << " rec " << int(rx_error_count) << ")";
  }
  return s.str();
}

}  // namespace armeye::can
