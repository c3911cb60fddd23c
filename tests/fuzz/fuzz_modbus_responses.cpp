// Fuzz target: Modbus TCP responses to the feedback read the servo driver makes each cycle.
//
// The input chooses a register map (as the configuration would) and then is the raw response a
// server sends: libmodbus parses it over a socket pair exactly as it does a TCP connection, and
// the registers it accepts go through the map's decoder. Beyond not crashing: a complete read of
// the map's feedback span always decodes, and any register vector decodes or is refused.
#include <sys/socket.h>
#include <unistd.h>

#include <modbus/modbus.h>

#include <fuzzer/FuzzedDataProvider.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "armeye/protocols/modbus_registers.hpp"
#include "fuzz_support.hpp"

namespace {

using namespace armeye;

int Address(FuzzedDataProvider& in, bool optional) {
  // Mostly small, overlapping-prone addresses; sometimes the edges of the address space.
  switch (in.ConsumeIntegralInRange<int>(0, 7)) {
    case 0:
      return optional ? -1 : 0;
    case 1:
      return in.ConsumeIntegralInRange<int>(65530, 65536);
    default:
      return in.ConsumeIntegralInRange<int>(0, 24);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  modbus::RegisterMap map;
  map.control_word = Address(in, false);
  map.target = Address(in, false);
  map.status_word = Address(in, false);
  map.actual_position = Address(in, false);
  map.actual_velocity = Address(in, true);
  map.fault_code = Address(in, true);
  map.word_order = in.ConsumeBool() ? modbus::WordOrder::kBig : modbus::WordOrder::kLittle;
  std::string error;
  if (!map.IsValid(&error)) {
    fuzz::RequireOneLine("RegisterMap::IsValid", error);
    return 0;
  }
  int start = 0;
  int count = 0;
  map.FeedbackSpan(&start, &count);
  const bool patch_transaction = in.ConsumeBool();
  std::vector<std::uint8_t> response = in.ConsumeRemainingBytes<std::uint8_t>();
  if (patch_transaction && response.size() >= 2) {
    response[0] = 0;  // libmodbus numbers its first request 1
    response[1] = 1;
  }

  int fds[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM, 0, fds) != 0) return 0;
  modbus_t* ctx = modbus_new_tcp("127.0.0.1", 1502);
  modbus_set_socket(ctx, fds[0]);
  modbus_set_response_timeout(ctx, 0, 2000);
  if (!response.empty()) {
    (void)!::write(fds[1], response.data(), response.size());
  }
  std::vector<std::uint16_t> regs(static_cast<std::size_t>(std::max(count, 1)), 0);
  const int got = count <= MODBUS_MAX_READ_REGISTERS
                      ? modbus_read_registers(ctx, start, count, regs.data())
                      : -1;
  modbus_free(ctx);  // does not close a socket it did not open
  ::close(fds[0]);
  ::close(fds[1]);

  modbus::ServoFeedback feedback;
  if (got == count) {
    if (!modbus::DecodeFeedback(map, start, regs, &feedback)) {
      std::fprintf(stderr, "a complete feedback span did not decode\n");
      std::abort();
    }
  } else if (got > 0) {
    regs.resize(static_cast<std::size_t>(got));
    (void)modbus::DecodeFeedback(map, start, regs, &feedback);
  }
  // The servo side encodes what the driver decodes: the round trip must hold.
  std::vector<std::uint16_t> image(static_cast<std::size_t>(count), 0);
  modbus::EncodeFeedback(map, feedback, start, &image);
  modbus::ServoFeedback again;
  if (!modbus::DecodeFeedback(map, start, image, &again) ||
      again.status_word != feedback.status_word ||
      again.position_counts != feedback.position_counts) {
    std::fprintf(stderr, "feedback does not round-trip through its register image\n");
    std::abort();
  }
  return 0;
}
