// The RCB-4HV reply decoders (servo/rcb4.hpp). The first byte picks the decoder and its
// argument (command code or read length), the rest is the board's reply.
#include <cstddef>
#include <cstdint>

#include "mealassist/servo/rcb4.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t n) {
  using namespace mealassist::servo;
  if (n < 2) return 0;
  const std::uint8_t sel = data[0];
  const Bytes reply(data + 2, data + n);
  switch (sel & 7) {
    case 0: {
      const auto p = rcb4::decode_packet(reply);
      if (p.ok() && p.value->payload.size() + 3 != reply.size()) __builtin_trap();
      break;
    }
    case 1:
      (void)rcb4::decode_ack(reply, data[1]);
      break;
    case 2: {
      const int len = data[1] % 140;
      const auto r = rcb4::decode_read_reply(reply, len);
      if (r.ok() && static_cast<int>(r.value->size()) != len) __builtin_trap();
      break;
    }
    case 3: {
      const auto p = rcb4::decode_position_reply(reply);
      if (p.ok() && (*p.value < -32768 || *p.value > 32767)) __builtin_trap();
      break;
    }
    case 4:
      (void)rcb4::decode_version_reply(reply);
      break;
    default:
      (void)rcb4::checksum(reply);
      break;
  }
  return 0;
}
