// CANopen (CiA 301) messages as CAN frames: NMT, SYNC, heartbeat, EMCY, expedited SDO and PDOs,
// with the CiA 402 objects a position-controlled joint uses.
//
// Inputs/outputs: node ids 1..127 (0 = all nodes for NMT), object index/sub-index, values as
// little-endian u32 of 1..4 bytes; every Encode* returns the exact frame on the wire and every
// Decode* checks the COB-ID, the length and the command specifier and returns false (with a
// sentence in *error when given) on anything else. Pure functions, no I/O, thread-safe.
//
// Predefined connection set (CiA 301 7.3.3): NMT 0x000, SYNC 0x080, EMCY 0x080+node,
// TPDO1..2 0x180/0x280+node, RPDO1 0x200+node, SDO server->client 0x580+node,
// client->server 0x600+node, heartbeat 0x700+node.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "armeye/protocols/can_frame.hpp"

namespace armeye::canopen {

using can::Frame;

inline constexpr std::uint32_t kCobNmt = 0x000;
inline constexpr std::uint32_t kCobSync = 0x080;
inline constexpr std::uint32_t kCobEmcy = 0x080;
inline constexpr std::uint32_t kCobTpdo1 = 0x180;
inline constexpr std::uint32_t kCobRpdo1 = 0x200;
inline constexpr std::uint32_t kCobTpdo2 = 0x280;
inline constexpr std::uint32_t kCobSdoTx = 0x580;  ///< server (drive) -> client (master)
inline constexpr std::uint32_t kCobSdoRx = 0x600;  ///< client (master) -> server (drive)
inline constexpr std::uint32_t kCobHeartbeat = 0x700;

/// Node id of a frame's COB-ID (low 7 bits) and its function code (COB-ID & 0x780).
inline std::uint8_t NodeOf(const Frame& f) {
  return static_cast<std::uint8_t>(f.id & 0x7F);
}
inline std::uint32_t FunctionOf(const Frame& f) {
  return f.id & 0x780;
}

// ---- NMT -------------------------------------------------------------------------------------
enum class NmtCommand : std::uint8_t {
  kStart = 0x01,
  kStop = 0x02,
  kEnterPreOperational = 0x80,
  kResetNode = 0x81,
  kResetCommunication = 0x82,
};
/// NMT node control: COB 0x000, 2 bytes [command, node] (node 0 = all nodes).
Frame EncodeNmt(NmtCommand command, std::uint8_t node);
bool DecodeNmt(const Frame& f, NmtCommand* command, std::uint8_t* node, std::string* error);

/// NMT state a node reports in its heartbeat.
enum class NmtState : std::uint8_t {
  kBootUp = 0x00,
  kStopped = 0x04,
  kOperational = 0x05,
  kPreOperational = 0x7F,
};
const char* ToString(NmtState s);

// ---- Heartbeat and SYNC ---------------------------------------------------------------------
/// Heartbeat producer: COB 0x700+node, 1 byte state (toggle bit 7 zero).
Frame EncodeHeartbeat(std::uint8_t node, NmtState state);
bool DecodeHeartbeat(const Frame& f, std::uint8_t* node, NmtState* state, std::string* error);

/// SYNC: COB 0x080, no data, or 1 byte counter 1..240 (CiA 301 0x1019).
Frame EncodeSync(std::optional<std::uint8_t> counter = std::nullopt);
bool IsSync(const Frame& f);

// ---- EMCY -----------------------------------------------------------------------------------
struct Emcy {
  std::uint16_t error_code = 0;     ///< CiA 301/402 error code, 0x0000 = error reset
  std::uint8_t error_register = 0;  ///< object 0x1001
  std::array<std::uint8_t, 5> manufacturer{};
  bool operator==(const Emcy&) const = default;
};
/// EMCY: COB 0x080+node (node 1..127), 8 bytes [code lo, code hi, register, 5 manufacturer].
Frame EncodeEmcy(std::uint8_t node, const Emcy& emcy);
bool DecodeEmcy(const Frame& f, std::uint8_t* node, Emcy* emcy, std::string* error);
/// Text of an error code by CiA 301/402 class, e.g. 0x2310 "continuous over-current".
std::string DescribeEmcyCode(std::uint16_t code);

// ---- SDO (expedited only; segmented and block transfers are answered with an abort) ----------
/// SDO abort codes (CiA 301 table 22) the drivers and the simulated drives use.
enum SdoAbort : std::uint32_t {
  kSdoAbortToggle = 0x05030000,
  kSdoAbortTimeout = 0x05040000,
  kSdoAbortCommandSpecifier = 0x05040001,
  kSdoAbortUnsupportedAccess = 0x06010000,
  kSdoAbortWriteOnly = 0x06010001,
  kSdoAbortReadOnly = 0x06010002,
  kSdoAbortNoObject = 0x06020000,
  kSdoAbortNotMappable = 0x06040041,
  kSdoAbortPdoLength = 0x06040042,
  kSdoAbortTypeLength = 0x06070010,
  kSdoAbortNoSubIndex = 0x06090011,
  kSdoAbortValueRange = 0x06090030,
  kSdoAbortValueTooHigh = 0x06090031,
  kSdoAbortValueTooLow = 0x06090032,
  kSdoAbortGeneral = 0x08000000,
  kSdoAbortCannotStore = 0x08000020,
  kSdoAbortLocalControl = 0x08000021,
  kSdoAbortDeviceState = 0x08000022,
};
/// Text of an abort code, e.g. 0x06020000 "object does not exist in the object dictionary".
std::string DescribeSdoAbort(std::uint32_t code);

/// A client -> server request (what a drive receives on 0x600+node).
struct SdoRequest {
  enum class Kind { kUpload, kDownload, kAbort } kind = Kind::kUpload;
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  std::uint32_t value = 0;  ///< download data (little-endian, size bytes) or abort code
  std::uint8_t size = 0;    ///< download: 1..4, 0 = size not indicated
  bool operator==(const SdoRequest&) const = default;
};
/// A server -> client response (what the master receives on 0x580+node).
struct SdoResponse {
  enum class Kind { kUpload, kDownload, kAbort } kind = Kind::kUpload;
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  std::uint32_t value = 0;  ///< upload data or abort code
  std::uint8_t size = 0;    ///< upload: 1..4, 0 = size not indicated (4 bytes given)
  bool operator==(const SdoResponse&) const = default;
};

/// Expedited download request: cs 0x23/0x27/0x2B/0x2F for 4/3/2/1 bytes.
Frame EncodeSdoDownload(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                        std::uint32_t value, std::uint8_t size);
/// Upload (read) request: cs 0x40.
Frame EncodeSdoUpload(std::uint8_t node, std::uint16_t index, std::uint8_t subindex);
/// Abort sent by either side (server: on 0x580+node, client: on 0x600+node): cs 0x80.
Frame EncodeSdoAbort(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                     std::uint32_t code, bool from_server);
/// Download confirmation: cs 0x60.
Frame EncodeSdoDownloadResponse(std::uint8_t node, std::uint16_t index, std::uint8_t subindex);
/// Expedited upload response with size indicated: cs 0x43/0x47/0x4B/0x4F.
Frame EncodeSdoUploadResponse(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                              std::uint32_t value, std::uint8_t size);

/// Server side: decodes a request on 0x600+node. A segmented or block initiate is reported as
/// false with *abort = kSdoAbortCommandSpecifier so the server can answer with that abort.
bool DecodeSdoRequest(const Frame& f, std::uint8_t* node, SdoRequest* request, std::uint32_t* abort,
                      std::string* error);
/// Client side: decodes a response on 0x580+node (segmented upload initiate is an error).
bool DecodeSdoResponse(const Frame& f, std::uint8_t* node, SdoResponse* response,
                       std::string* error);

// ---- PDOs -----------------------------------------------------------------------------------
/// One PDO mapping entry (objects 0x1600.., 0x1A00..): index << 16 | subindex << 8 | bits.
struct PdoMapEntry {
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  std::uint8_t bits = 0;  ///< 8, 16 or 32
  std::uint32_t Encode() const {
    return (std::uint32_t(index) << 16) | (std::uint32_t(subindex) << 8) | bits;
  }
  static PdoMapEntry Decode(std::uint32_t v) {
    return {static_cast<std::uint16_t>(v >> 16), static_cast<std::uint8_t>(v >> 8),
            static_cast<std::uint8_t>(v)};
  }
  bool operator==(const PdoMapEntry&) const = default;
};
/// Total bytes of a mapping; false when an entry is not 8/16/32 bits or the total exceeds 8.
bool PdoMappingBytes(const std::vector<PdoMapEntry>& mapping, std::size_t* bytes);
/// Packs values (one per entry, little-endian, truncated to the entry's width) into a PDO.
Frame PackPdo(std::uint32_t cob_id, const std::vector<PdoMapEntry>& mapping,
              const std::vector<std::uint32_t>& values);
/// Unpacks a PDO by its mapping; false when the frame is shorter than the mapping.
bool UnpackPdo(const Frame& f, const std::vector<PdoMapEntry>& mapping,
               std::vector<std::uint32_t>* values);

// ---- CiA 402 objects and the PDO layout armeye configures on every drive ---------------------
inline constexpr std::uint16_t kObjErrorRegister = 0x1001;
inline constexpr std::uint16_t kObjProducerHeartbeatTime = 0x1017;  ///< u16 ms
inline constexpr std::uint16_t kObjRpdo1Communication = 0x1400;
inline constexpr std::uint16_t kObjRpdo1Mapping = 0x1600;
inline constexpr std::uint16_t kObjTpdo1Communication = 0x1800;
inline constexpr std::uint16_t kObjTpdo2Communication = 0x1801;
inline constexpr std::uint16_t kObjTpdo1Mapping = 0x1A00;
inline constexpr std::uint16_t kObjTpdo2Mapping = 0x1A01;
inline constexpr std::uint16_t kObjErrorCode = 0x603F;                ///< u16 last error code
inline constexpr std::uint16_t kObjControlword = 0x6040;              ///< u16
inline constexpr std::uint16_t kObjStatusword = 0x6041;               ///< u16
inline constexpr std::uint16_t kObjModesOfOperation = 0x6060;         ///< i8
inline constexpr std::uint16_t kObjModesOfOperationDisplay = 0x6061;  ///< i8
inline constexpr std::uint16_t kObjPositionActual = 0x6064;           ///< i32 counts
inline constexpr std::uint16_t kObjFollowingErrorWindow = 0x6065;     ///< u32 counts
inline constexpr std::uint16_t kObjVelocityActual = 0x606C;           ///< i32 counts/s
inline constexpr std::uint16_t kObjTargetPosition = 0x607A;           ///< i32 counts
inline constexpr std::uint16_t kObjSoftwarePositionLimit = 0x607D;    ///< sub 1 min, 2 max, i32
inline constexpr std::uint16_t kObjMaxProfileVelocity = 0x607F;       ///< u32 counts/s
inline constexpr std::uint16_t kObjMaxAcceleration = 0x60C5;          ///< u32 counts/s^2
inline constexpr std::int8_t kModeCyclicSynchronousPosition = 8;

/// RPDO1: controlword 0x6040 (16) + target position 0x607A (32), 6 bytes.
std::vector<PdoMapEntry> Rpdo1Mapping();
/// TPDO1: statusword 0x6041 (16) + position actual 0x6064 (32), 6 bytes.
std::vector<PdoMapEntry> Tpdo1Mapping();
/// TPDO2: velocity actual 0x606C (32), 4 bytes.
std::vector<PdoMapEntry> Tpdo2Mapping();

struct DriveCommand {
  std::uint16_t controlword = 0;
  std::int32_t target_position_counts = 0;
  bool operator==(const DriveCommand&) const = default;
};
struct DriveFeedback {
  std::uint16_t statusword = 0;
  std::int32_t position_counts = 0;
  bool operator==(const DriveFeedback&) const = default;
};
Frame EncodeRpdo1(std::uint8_t node, const DriveCommand& command);
bool DecodeRpdo1(const Frame& f, std::uint8_t* node, DriveCommand* command, std::string* error);
Frame EncodeTpdo1(std::uint8_t node, const DriveFeedback& feedback);
bool DecodeTpdo1(const Frame& f, std::uint8_t* node, DriveFeedback* feedback, std::string* error);
Frame EncodeTpdo2(std::uint8_t node, std::int32_t velocity_counts_s);
bool DecodeTpdo2(const Frame& f, std::uint8_t* node, std::int32_t* velocity_counts_s,
                 std::string* error);

}  // namespace armeye::canopen
