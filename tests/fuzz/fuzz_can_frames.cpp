// Fuzz target: 16-byte CAN wire frames (what the virtual bus and SocketCAN deliver) through
// every CANopen / CiA 402 decoder the master and the simulated drives run on received frames.
// Beyond not crashing: what decodes re-encodes to a frame that decodes to the same value.
#include <cstdlib>
#include <string>

#include "armeye/protocols/can_frame.hpp"
#include "armeye/protocols/canopen.hpp"
#include "armeye/protocols/cia402.hpp"
#include "fuzz_support.hpp"

namespace {

using namespace armeye;

void Check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz_can_frames: %s\n", what);
    std::abort();
  }
}

void DecodeAsCanopen(const can::Frame& f) {
  std::string error;
  std::uint8_t node = 0;

  canopen::NmtCommand nmt{};
  if (canopen::DecodeNmt(f, &nmt, &node, &error)) {
    canopen::NmtCommand again{};
    std::uint8_t node2 = 0;
    Check(canopen::DecodeNmt(canopen::EncodeNmt(nmt, node), &again, &node2, &error) &&
              again == nmt && node2 == node,
          "NMT does not round-trip");
  }
  canopen::NmtState hb{};
  if (canopen::DecodeHeartbeat(f, &node, &hb, &error)) {
    (void)canopen::ToString(hb);
  }
  (void)canopen::IsSync(f);
  canopen::Emcy emcy{};
  if (canopen::DecodeEmcy(f, &node, &emcy, &error)) {
    (void)canopen::DescribeEmcyCode(emcy.error_code);
  }
  canopen::SdoRequest request;
  std::uint32_t abort = 0;
  if (!canopen::DecodeSdoRequest(f, &node, &request, &abort, &error)) {
    fuzz::RequireOneLine("DecodeSdoRequest", error);
  }
  canopen::SdoResponse response;
  if (canopen::DecodeSdoResponse(f, &node, &response, &error)) {
    if (response.kind == canopen::SdoResponse::Kind::kAbort) {
      fuzz::RequireOneLine("DescribeSdoAbort", canopen::DescribeSdoAbort(response.value));
    }
  } else {
    fuzz::RequireOneLine("DecodeSdoResponse", error);
  }
  canopen::DriveCommand command;
  if (canopen::DecodeRpdo1(f, &node, &command, &error)) {
    canopen::DriveCommand again;
    std::uint8_t node2 = 0;
    Check(canopen::DecodeRpdo1(canopen::EncodeRpdo1(node, command), &node2, &again, &error) &&
              again == command && node2 == node,
          "RPDO1 does not round-trip");
    (void)cia402::ToString(cia402::DecodeControlword(command.controlword));
  }
  canopen::DriveFeedback feedback;
  if (canopen::DecodeTpdo1(f, &node, &feedback, &error)) {
    canopen::DriveFeedback again;
    std::uint8_t node2 = 0;
    Check(canopen::DecodeTpdo1(canopen::EncodeTpdo1(node, feedback), &node2, &again, &error) &&
              again == feedback && node2 == node,
          "TPDO1 does not round-trip");
    const cia402::State state = cia402::DecodeStatusword(feedback.statusword);
    (void)cia402::ToString(state);
    bool enabled = false;
    (void)cia402::NextControlwordToEnable(state, command.controlword, &enabled);
  }
  std::int32_t velocity = 0;
  (void)canopen::DecodeTpdo2(f, &node, &velocity, &error);
  std::vector<std::uint32_t> values;
  (void)canopen::UnpackPdo(f, canopen::Tpdo1Mapping(), &values);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // The input is a stream of wire frames; a trailing partial frame is decoded too (it must be
  // rejected with a reason, as a short read from the hub would be).
  for (std::size_t off = 0; off < size || off == 0; off += can::kWireSize) {
    const std::size_t n = std::min(can::kWireSize, size - off);
    can::Frame frame;
    std::string error;
    if (!can::DecodeWire(data + off, n, &frame, &error)) {
      fuzz::RequireOneLine("DecodeWire", error);
      if (size == 0) break;
      continue;
    }
    Check(frame.IsValid(&error), "DecodeWire accepted an invalid frame");
    can::Frame again;
    const can::WireFrame wire = can::EncodeWire(frame);
    Check(can::DecodeWire(wire.data(), wire.size(), &again, &error) && again.id == frame.id &&
              again.dlc == frame.dlc && again.extended == frame.extended &&
              again.remote == frame.remote && again.error == frame.error,
          "wire frame does not round-trip");
    (void)can::ToString(frame);
    if (frame.error) {
      fuzz::RequireOneLine("ErrorFrameInfo::Describe", can::DecodeErrorFrame(frame).Describe());
    } else {
      DecodeAsCanopen(frame);
    }
    if (size == 0) break;
  }
  return 0;
}
