// Fuzz target: scan requests as any DDS publisher on the domain may send them (Cyclone has
// already checked the CDR framing; every field value and every string byte is the sender's).
// The daemon's path: decode, validate against the image size, answer with a result echoing the
// request, and the JSON forms `armeye listen --json` prints. Beyond not crashing: validation
// gives one line, results round-trip through their DDS form, JSON always serialises.
#include <fuzzer/FuzzedDataProvider.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "armeye/daemon/interface.hpp"
#include "dds_codec.hpp"
#include "fuzz_support.hpp"

namespace {

void Check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz_dds_requests: %s\n", what);
    std::abort();
  }
}

// What `armeye listen --json` and `armeye request --json` print for a sample.
std::string Print(const nlohmann::json& j) {
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace armeye::daemon;
  using namespace armeye::daemon::dds_codec;
  FuzzedDataProvider in(data, size);
  armeye_msgs_msg_dds__ScanRequest_ sample{};
  sample.header.stamp.sec = in.ConsumeIntegral<std::int32_t>();
  sample.header.stamp.nanosec = in.ConsumeIntegral<std::uint32_t>();
  std::string frame_id = in.ConsumeRandomLengthString(64);
  sample.header.frame_id = frame_id.data();
  sample.mode = in.ConsumeIntegral<std::uint8_t>();
  sample.seed_u = in.ConsumeIntegral<std::int32_t>();
  sample.seed_v = in.ConsumeIntegral<std::int32_t>();
  const int width = in.ConsumeIntegralInRange<int>(0, 4096);
  const int height = in.ConsumeIntegralInRange<int>(0, 4096);
  // CDR strings end at their first NUL, as Cyclone delivers them.
  std::string id = in.ConsumeBytesAsString(in.remaining_bytes());
  id = id.substr(0, id.find('\0'));
  sample.request_id = id.data();

  const ScanRequest request = DecodeRequest(sample);
  Check(request.request_id == id, "request_id changed in decoding");
  std::string error;
  const bool valid = ValidateRequest(request, width, height, &error);
  if (!valid) armeye::fuzz::RequireOneLine("ValidateRequest", error);
  (void)ModeName(request.mode);

  ScanResult result;
  result.request_id = request.request_id;
  result.mode = request.mode;
  result.status = valid ? ResultStatus::kAccepted : ResultStatus::kRejected;
  result.message = valid ? "accepted" : error;
  result.stamp_ns = request.stamp_ns;
  armeye_msgs_msg_dds__ScanResult_ wire{};
  EncodeResult(result, &wire);
  const ScanResult back = DecodeResult(wire);
  dds_sample_free(&wire, &armeye_msgs_msg_dds__ScanResult__desc, DDS_FREE_CONTENTS);
  Check(back.request_id == result.request_id && back.message == result.message &&
            back.status == result.status && back.mode == (result.mode & 0xff),
        "a result does not round-trip through its DDS form");

  (void)Print(ToJson(request));
  (void)Print(ToJson(back));
  return 0;
}
