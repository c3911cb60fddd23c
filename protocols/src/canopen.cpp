#include "armeye/protocols/canopen.hpp"

#include <cstdio>

namespace armeye::canopen {
namespace {

Frame Make(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  Frame f;
  f.id = id;
  f.dlc = static_cast<std::uint8_t>(bytes.size());
  int i = 0;
  for (std::uint8_t b : bytes) f.data[i++] = b;
  return f;
}

bool Fail(std::string* error, const std::string& what) {
  if (error) *error = what;
  return false;
}

std::string Hex(std::uint32_t v, int digits) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%0*X", digits, v);
  return buf;
}

bool CheckCob(const Frame& f, std::uint32_t function, bool node_required, std::string* error,
              const char* what) {
  if (f.extended || f.remote || f.error || FunctionOf(f) != function) {
    return Fail(error, std::string(what) + ": frame " + ToString(f) + " has another COB-ID");
  }
  if (node_required && NodeOf(f) == 0) {
    return Fail(error, std::string(what) + ": frame " + ToString(f) + " has node id 0");
  }
  return true;
}

std::uint16_t U16(const Frame& f, int at) {
  return static_cast<std::uint16_t>(f.data[at] | (f.data[at + 1] << 8));
}
std::uint32_t U32(const Frame& f, int at) {
  return std::uint32_t(f.data[at]) | (std::uint32_t(f.data[at + 1]) << 8) |
         (std::uint32_t(f.data[at + 2]) << 16) | (std::uint32_t(f.data[at + 3]) << 24);
}

Frame SdoFrame(std::uint32_t id, std::uint8_t cs, std::uint16_t index, std::uint8_t sub,
               std::uint32_t value) {
  return Make(id, {cs, static_cast<std::uint8_t>(index), static_cast<std::uint8_t>(index >> 8), sub,
                   static_cast<std::uint8_t>(value), static_cast<std::uint8_t>(value >> 8),
                   static_cast<std::uint8_t>(value >> 16), static_cast<std::uint8_t>(value >> 24)});
}

std::uint32_t MaskToSize(std::uint32_t value, std::uint8_t size) {
  return size >= 4 || size == 0 ? value : value & ((1U << (8 * size)) - 1U);
}

}  // namespace

Frame EncodeNmt(NmtCommand command, std::uint8_t node) {
  return Make(kCobNmt, {static_cast<std::uint8_t>(command), node});
}

bool DecodeNmt(const Frame& f, NmtCommand* command, std::uint8_t* node, std::string* error) {
  if (f.extended || f.remote || f.error || f.id != kCobNmt) {
    return Fail(error, "NMT: frame " + ToString(f) + " is not on COB-ID 0x000");
  }
  if (f.dlc != 2) return Fail(error, "NMT: " + std::to_string(f.dlc) + " data bytes (expected 2)");
  switch (f.data[0]) {
    case 0x01:
    case 0x02:
    case 0x80:
    case 0x81:
    case 0x82:
      break;
    default:
      return Fail(error, "NMT: unknown command specifier " + Hex(f.data[0], 2));
  }
  if (f.data[1] > 127) return Fail(error, "NMT: node id " + std::to_string(f.data[1]) + " > 127");
  *command = static_cast<NmtCommand>(f.data[0]);
  *node = f.data[1];
  return true;
}

const char* ToString(NmtState s) {
  switch (s) {
    case NmtState::kBootUp:
      return "boot-up";
    case NmtState::kStopped:
      return "stopped";
    case NmtState::kOperational:
      return "operational";
    case NmtState::kPreOperational:
      return "pre-operational";
  }
  return "unknown";
}

Frame EncodeHeartbeat(std::uint8_t node, NmtState state) {
  return Make(kCobHeartbeat + node, {static_cast<std::uint8_t>(state)});
}

bool DecodeHeartbeat(const Frame& f, std::uint8_t* node, NmtState* state, std::string* error) {
  if (!CheckCob(f, kCobHeartbeat, true, error, "heartbeat")) return false;
  if (f.dlc != 1) {
    return Fail(error, "heartbeat: " + std::to_string(f.dlc) + " data bytes (expected 1)");
  }
  const std::uint8_t s = f.data[0] & 0x7F;  // bit 7 is the node-guarding toggle bit
  if (s != 0x00 && s != 0x04 && s != 0x05 && s != 0x7F) {
    return Fail(error, "heartbeat: unknown NMT state " + Hex(s, 2));
  }
  *node = NodeOf(f);
  *state = static_cast<NmtState>(s);
  return true;
}

Frame EncodeSync(std::optional<std::uint8_t> counter) {
  if (counter) return Make(kCobSync, {*counter});
  return Make(kCobSync, {});
}

bool IsSync(const Frame& f) {
  return !f.extended && !f.remote && !f.error && f.id == kCobSync && f.dlc <= 1;
}

Frame EncodeEmcy(std::uint8_t node, const Emcy& e) {
  const auto& m = e.manufacturer;
  return Make(kCobEmcy + node, {static_cast<std::uint8_t>(e.error_code),
                                static_cast<std::uint8_t>(e.error_code >> 8), e.error_register,
                                m[0], m[1], m[2], m[3], m[4]});
}

bool DecodeEmcy(const Frame& f, std::uint8_t* node, Emcy* emcy, std::string* error) {
  if (!CheckCob(f, kCobEmcy, true, error, "EMCY")) return false;
  if (f.dlc != 8) return Fail(error, "EMCY: " + std::to_string(f.dlc) + " data bytes (expected 8)");
  Emcy e;
  e.error_code = U16(f, 0);
  e.error_register = f.data[2];
  for (int i = 0; i < 5; ++i) e.manufacturer[i] = f.data[3 + i];
  *node = NodeOf(f);
  *emcy = e;
  return true;
}

std::string DescribeEmcyCode(std::uint16_t code) {
  struct Entry {
    std::uint16_t code, mask;
    const char* text;
  };
  // Most specific first (CiA 301 table 21, CiA 402 annex).
  static const Entry kTable[] = {
      {0x0000, 0xFFFF, "error reset or no error"},
      {0x2310, 0xFFFF, "continuous over-current"},
      {0x2320, 0xFFFF, "short circuit at outputs"},
      {0x3210, 0xFFFF, "DC link over-voltage"},
      {0x3220, 0xFFFF, "DC link under-voltage"},
      {0x4210, 0xFFFF, "excess temperature device"},
      {0x4310, 0xFFFF, "excess temperature drive"},
      {0x5530, 0xFFFF, "data storage (EEPROM) failure"},
      {0x7121, 0xFFFF, "motor blocked"},
      {0x7305, 0xFFFF, "incremental sensor 1 fault"},
      {0x8110, 0xFFFF, "CAN overrun, objects lost"},
      {0x8120, 0xFFFF, "CAN in error-passive mode"},
      {0x8130, 0xFFFF, "life guard or heartbeat error"},
      {0x8140, 0xFFFF, "recovered from bus-off"},
      {0x8210, 0xFFFF, "PDO not processed due to length error"},
      {0x8611, 0xFFFF, "following error"},
      {0x1000, 0xFF00, "generic error"},
      {0x2000, 0xF000, "current"},
      {0x3000, 0xF000, "voltage"},
      {0x4000, 0xF000, "temperature"},
      {0x5000, 0xF000, "device hardware"},
      {0x6000, 0xF000, "device software"},
      {0x7000, 0xF000, "additional modules"},
      {0x8000, 0xF000, "monitoring"},
      {0x9000, 0xFF00, "external error"},
      {0xF000, 0xFF00, "additional functions"},
      {0xFF00, 0xFF00, "device specific"},
  };
  for (const Entry& e : kTable) {
    if ((code & e.mask) == e.code) return Hex(code, 4) + " " + e.text;
  }
  return Hex(code, 4) + " unknown error";
}

std::string DescribeSdoAbort(std::uint32_t code) {
  const char* text = "unknown abort code";
  switch (code) {
    case kSdoAbortToggle:
      text = "toggle bit not alternated";
      break;
    case kSdoAbortTimeout:
      text = "SDO protocol timed out";
      break;
    case kSdoAbortCommandSpecifier:
      text = "client/server command specifier not valid";
      break;
    case kSdoAbortUnsupportedAccess:
      text = "unsupported access to an object";
      break;
    case kSdoAbortWriteOnly:
      text = "attempt to read a write-only object";
      break;
    case kSdoAbortReadOnly:
      text = "attempt to write a read-only object";
      break;
    case kSdoAbortNoObject:
      text = "object does not exist in the object dictionary";
      break;
    case kSdoAbortNotMappable:
      text = "object cannot be mapped to the PDO";
      break;
    case kSdoAbortPdoLength:
      text = "mapped objects exceed the PDO length";
      break;
    case kSdoAbortTypeLength:
      text = "data type does not match, length does not match";
      break;
    case kSdoAbortNoSubIndex:
      text = "sub-index does not exist";
      break;
    case kSdoAbortValueRange:
      text = "value range of parameter exceeded";
      break;
    case kSdoAbortValueTooHigh:
      text = "value of parameter written too high";
      break;
    case kSdoAbortValueTooLow:
      text = "value of parameter written too low";
      break;
    case kSdoAbortGeneral:
      text = "general error";
      break;
    case kSdoAbortCannotStore:
      text = "data cannot be transferred or stored";
      break;
    case kSdoAbortLocalControl:
      text = "data cannot be transferred because of local control";
      break;
    case kSdoAbortDeviceState:
      text = "data cannot be transferred in the present device state";
      break;
    default:
      break;
  }
  return Hex(code, 8) + " " + text;
}

Frame EncodeSdoDownload(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                        std::uint32_t value, std::uint8_t size) {
  if (size < 1 || size > 4) size = 4;
  const std::uint8_t cs = static_cast<std::uint8_t>(0x23 | ((4 - size) << 2));
  return SdoFrame(kCobSdoRx + node, cs, index, subindex, MaskToSize(value, size));
}

Frame EncodeSdoUpload(std::uint8_t node, std::uint16_t index, std::uint8_t subindex) {
  return SdoFrame(kCobSdoRx + node, 0x40, index, subindex, 0);
}

Frame EncodeSdoAbort(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                     std::uint32_t code, bool from_server) {
  return SdoFrame((from_server ? kCobSdoTx : kCobSdoRx) + node, 0x80, index, subindex, code);
}

Frame EncodeSdoDownloadResponse(std::uint8_t node, std::uint16_t index, std::uint8_t subindex) {
  return SdoFrame(kCobSdoTx + node, 0x60, index, subindex, 0);
}

Frame EncodeSdoUploadResponse(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                              std::uint32_t value, std::uint8_t size) {
  if (size < 1 || size > 4) size = 4;
  const std::uint8_t cs = static_cast<std::uint8_t>(0x43 | ((4 - size) << 2));
  return SdoFrame(kCobSdoTx + node, cs, index, subindex, MaskToSize(value, size));
}

bool DecodeSdoRequest(const Frame& f, std::uint8_t* node, SdoRequest* request, std::uint32_t* abort,
                      std::string* error) {
  if (abort) *abort = 0;
  if (!CheckCob(f, kCobSdoRx, true, error, "SDO request")) return false;
  if (f.dlc != 8) {
    return Fail(error, "SDO request: " + std::to_string(f.dlc) + " data bytes (expected 8)");
  }
  SdoRequest r;
  r.index = U16(f, 1);
  r.subindex = f.data[3];
  const std::uint8_t cs = f.data[0];
  const std::uint8_t ccs = cs >> 5;
  if (ccs == 1) {  // initiate download
    const bool expedited = cs & 0x02;
    const bool size_indicated = cs & 0x01;
    if (!expedited) {
      if (abort) *abort = kSdoAbortCommandSpecifier;
      return Fail(error, "SDO request: segmented download is not supported");
    }
    r.kind = SdoRequest::Kind::kDownload;
    r.size = size_indicated ? static_cast<std::uint8_t>(4 - ((cs >> 2) & 0x03)) : 0;
    r.value = MaskToSize(U32(f, 4), r.size);
  } else if (ccs == 2) {  // initiate upload
    r.kind = SdoRequest::Kind::kUpload;
  } else if (ccs == 4) {  // abort transfer
    r.kind = SdoRequest::Kind::kAbort;
    r.value = U32(f, 4);
  } else {
    if (abort) *abort = kSdoAbortCommandSpecifier;
    return Fail(error, "SDO request: command specifier " + Hex(cs, 2) + " is not supported");
  }
  *node = NodeOf(f);
  *request = r;
  return true;
}

bool DecodeSdoResponse(const Frame& f, std::uint8_t* node, SdoResponse* response,
                       std::string* error) {
  if (!CheckCob(f, kCobSdoTx, true, error, "SDO response")) return false;
  if (f.dlc != 8) {
    return Fail(error, "SDO response: " + std::to_string(f.dlc) + " data bytes (expected 8)");
  }
  SdoResponse r;
  r.index = U16(f, 1);
  r.subindex = f.data[3];
  const std::uint8_t cs = f.data[0];
  const std::uint8_t scs = cs >> 5;
  if (scs == 2) {  // initiate upload response
    if (!(cs & 0x02)) return Fail(error, "SDO response: segmented upload is not supported");
    r.kind = SdoResponse::Kind::kUpload;
    r.size = (cs & 0x01) ? static_cast<std::uint8_t>(4 - ((cs >> 2) & 0x03)) : 0;
    r.value = MaskToSize(U32(f, 4), r.size);
  } else if (scs == 3) {
    r.kind = SdoResponse::Kind::kDownload;
  } else if (scs == 4) {
    r.kind = SdoResponse::Kind::kAbort;
    r.value = U32(f, 4);
  } else {
    return Fail(error, "SDO response: command specifier " + Hex(cs, 2) + " is not supported");
  }
  *node = NodeOf(f);
  *response = r;
  return true;
}

bool PdoMappingBytes(const std::vector<PdoMapEntry>& mapping, std::size_t* bytes) {
  std::size_t total = 0;
  for (const PdoMapEntry& e : mapping) {
    if (e.bits != 8 && e.bits != 16 && e.bits != 32) return false;
    total += e.bits / 8;
  }
  if (total > 8) return false;
  *bytes = total;
  return true;
}

Frame PackPdo(std::uint32_t cob_id, const std::vector<PdoMapEntry>& mapping,
              const std::vector<std::uint32_t>& values) {
  Frame f;
  f.id = cob_id;
  std::size_t at = 0;
  for (std::size_t i = 0; i < mapping.size() && i < values.size(); ++i) {
    const std::size_t n = mapping[i].bits / 8;
    if (at + n > 8) break;
    for (std::size_t b = 0; b < n; ++b)
      f.data[at + b] = static_cast<std::uint8_t>(values[i] >> (8 * b));
    at += n;
  }
  f.dlc = static_cast<std::uint8_t>(at);
  return f;
}

bool UnpackPdo(const Frame& f, const std::vector<PdoMapEntry>& mapping,
               std::vector<std::uint32_t>* values) {
  std::size_t bytes = 0;
  if (!PdoMappingBytes(mapping, &bytes) || f.dlc < bytes) return false;
  values->clear();
  std::size_t at = 0;
  for (const PdoMapEntry& e : mapping) {
    std::uint32_t v = 0;
    for (std::size_t b = 0; b < e.bits / 8u; ++b) v |= std::uint32_t(f.data[at + b]) << (8 * b);
    values->push_back(v);
    at += e.bits / 8;
  }
  return true;
}

std::vector<PdoMapEntry> Rpdo1Mapping() {
  return {{kObjControlword, 0, 16}, {kObjTargetPosition, 0, 32}};
}
std::vector<PdoMapEntry> Tpdo1Mapping() {
  return {{kObjStatusword, 0, 16}, {kObjPositionActual, 0, 32}};
}
std::vector<PdoMapEntry> Tpdo2Mapping() {
  return {{kObjVelocityActual, 0, 32}};
}

Frame EncodeRpdo1(std::uint8_t node, const DriveCommand& c) {
  return PackPdo(kCobRpdo1 + node, Rpdo1Mapping(),
                 {c.controlword, static_cast<std::uint32_t>(c.target_position_counts)});
}

bool DecodeRpdo1(const Frame& f, std::uint8_t* node, DriveCommand* c, std::string* error) {
  if (!CheckCob(f, kCobRpdo1, true, error, "RPDO1")) return false;
  std::vector<std::uint32_t> v;
  if (f.dlc != 6 || !UnpackPdo(f, Rpdo1Mapping(), &v)) {
    return Fail(error, "RPDO1: " + std::to_string(f.dlc) + " data bytes (expected 6)");
  }
  *node = NodeOf(f);
  c->controlword = static_cast<std::uint16_t>(v[0]);
  c->target_position_counts = static_cast<std::int32_t>(v[1]);
  return true;
}

Frame EncodeTpdo1(std::uint8_t node, const DriveFeedback& fb) {
  return PackPdo(kCobTpdo1 + node, Tpdo1Mapping(),
                 {fb.statusword, static_cast<std::uint32_t>(fb.position_counts)});
}

bool DecodeTpdo1(const Frame& f, std::uint8_t* node, DriveFeedback* fb, std::string* error) {
  if (!CheckCob(f, kCobTpdo1, true, error, "TPDO1")) return false;
  std::vector<std::uint32_t> v;
  if (f.dlc != 6 || !UnpackPdo(f, Tpdo1Mapping(), &v)) {
    return Fail(error, "TPDO1: " + std::to_string(f.dlc) + " data bytes (expected 6)");
  }
  *node = NodeOf(f);
  fb->statusword = static_cast<std::uint16_t>(v[0]);
  fb->position_counts = static_cast<std::int32_t>(v[1]);
  return true;
}

Frame EncodeTpdo2(std::uint8_t node, std::int32_t velocity_counts_s) {
  return PackPdo(kCobTpdo2 + node, Tpdo2Mapping(), {static_cast<std::uint32_t>(velocity_counts_s)});
}

bool DecodeTpdo2(const Frame& f, std::uint8_t* node, std::int32_t* velocity, std::string* error) {
  if (!CheckCob(f, kCobTpdo2, true, error, "TPDO2")) return false;
  std::vector<std::uint32_t> v;
  if (f.dlc != 4 || !UnpackPdo(f, Tpdo2Mapping(), &v)) {
    return Fail(error, "TPDO2: " + std::to_string(f.dlc) + " data bytes (expected 4)");
  }
  *node = NodeOf(f);
  *velocity = static_cast<std::int32_t>(v[0]);
  return true;
}

}  // namespace armeye::canopen
