// The ICS 3.5 reply decoders (servo/ics.hpp). The first byte picks the decoder and its
// arguments (servo id, baud rate, sub-command), the rest is the servo's reply. A decoder must
// return a value or a reason, and a position only inside the servo's range.
#include <array>
#include <cstddef>
#include <cstdint>

#include "mealassist/servo/ics.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t n) {
  using namespace mealassist::servo;
  if (n < 2) return 0;
  const std::uint8_t sel = data[0];
  const int id = data[1] & 0x1F;
  const Bytes reply(data + 2, data + n);
  const int baud = ics::kBaudRates[static_cast<std::size_t>(sel >> 6) % ics::kBaudRates.size()];
  constexpr std::array<ics::Sub, 5> subs = {ics::Sub::kStretch, ics::Sub::kSpeed,
                                            ics::Sub::kCurrent, ics::Sub::kTemperature,
                                            ics::Sub::kEeprom};
  const ics::Sub sub = subs[static_cast<std::size_t>((sel >> 3) & 7) % subs.size()];
  auto position_ok = [](const Decoded<int>& d) {
    if (d.ok() && *d.value != ics::kFreeCounts &&
        (*d.value < 0 || *d.value > 0x3FFF))  // 14 bits on the wire
      __builtin_trap();
  };
  switch (sel & 7) {
    case 0:
      position_ok(ics::decode_position_reply(reply, id, baud));
      break;
    case 1:
      (void)ics::decode_read_reply(reply, id, sub);
      break;
    case 2:
      position_ok(ics::decode_position_read_reply(reply, id));
      break;
    case 3: {
      const auto e = ics::decode_eeprom_reply(reply, id);
      if (e.ok()) (void)ics::parse_eeprom(*e.value);
      break;
    }
    case 4:
      (void)ics::decode_write_reply(reply, id, sub, data[1] & 0x7F);
      break;
    case 5:
      (void)ics::decode_id_reply(reply);
      break;
    default: {
      std::array<std::uint8_t, 64> image{};
      for (std::size_t i = 0; i < image.size() && i + 2 < n; ++i) image[i] = data[i + 2];
      const auto e = ics::parse_eeprom(image);
      if (e.ok()) (void)ics::baud_from_code(e.value->baud_code);
      break;
    }
  }
  return 0;
}
