#include "mealassist/servo/ics.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace mealassist::servo::ics {
namespace {

std::uint8_t u8(int v) { return static_cast<std::uint8_t>(v & 0xFF); }

void check_id(int id) {
  if (id < 0 || id > kMaxId)
    throw std::invalid_argument("ICS servo ID " + std::to_string(id) + " is outside 0..31");
}

Bytes position_frame(int id, int value14) {
  check_id(id);
  return {u8(0x80 | id), u8((value14 >> 7) & 0x7F), u8(value14 & 0x7F)};
}

std::string hex_of(const Bytes& b) {
  std::string s(1, '[');  // built up piecewise: GCC 12 warns falsely on "[" + str + "]"
  s += to_hex(b);
  s += ']';
  return s;
}

/// Common check of `R_CMD SC ...` replies of the parameter commands.
template <class T>
std::optional<Decoded<T>> check_param_header(const Bytes& reply, std::size_t want_len,
                                             std::uint8_t want_cmd, Sub sub) {
  if (reply.size() != want_len)
    return Decoded<T>::bad(Fault::kBadLength,
                           "expected " + std::to_string(want_len) + " reply bytes, got " +
                               std::to_string(reply.size()) + " " + hex_of(reply));
  if ((reply[0] & 0xE0) != (want_cmd & 0xE0))
    return Decoded<T>::bad(Fault::kWrongCommand, "reply command byte " + hex_of({reply[0]}) +
                                                     " is not the answer to this command");
  if (reply[0] != want_cmd)
    return Decoded<T>::bad(Fault::kWrongId, "reply from ID " + std::to_string(reply[0] & 0x1F) +
                                                ", expected ID " + std::to_string(want_cmd & 0x1F));
  if (reply[1] != static_cast<std::uint8_t>(sub))
    return Decoded<T>::bad(Fault::kWrongCommand, "reply sub-command " + hex_of({reply[1]}) +
                                                     " does not match the request");
  for (std::size_t i = 2; i < reply.size(); ++i)
    if (reply[i] & 0x80)
      return Decoded<T>::bad(Fault::kBadData, "data byte " + std::to_string(i) + " of " +
                                                  hex_of(reply) + " has its MSB set");
  return std::nullopt;
}

}  // namespace

bool is_supported_baud(int baud) {
  return std::find(kBaudRates.begin(), kBaudRates.end(), baud) != kBaudRates.end();
}

Bytes encode_position(int id, int counts) {
  if (counts < kMinCounts || counts > kMaxCounts)
    throw std::invalid_argument("ICS position " + std::to_string(counts) +
                                " is outside 3500..11500");
  return position_frame(id, counts);
}

Bytes encode_free(int id) { return position_frame(id, kFreeCounts); }

Bytes encode_read(int id, Sub sub) {
  check_id(id);
  return {u8(0xA0 | id), static_cast<std::uint8_t>(sub)};
}

Bytes encode_write(int id, Sub sub, int value) {
  check_id(id);
  int hi = 127;
  switch (sub) {
    case Sub::kStretch:
    case Sub::kSpeed:
    case Sub::kTemperature:
      hi = 127;
      break;
    case Sub::kCurrent:
      hi = 63;
      break;
    default:
      throw std::invalid_argument("ICS sub-command " + std::to_string(int(sub)) +
                                  " cannot be written with a single value");
  }
  if (value < 1 || value > hi)
    throw std::invalid_argument("ICS parameter value " + std::to_string(value) + " is outside 1.." +
                                std::to_string(hi));
  return {u8(0xC0 | id), static_cast<std::uint8_t>(sub), u8(value)};
}

Bytes encode_write_eeprom(int id, const std::array<std::uint8_t, 64>& eeprom) {
  check_id(id);
  Bytes b{u8(0xC0 | id), 0x00};
  for (auto v : eeprom) {
    if (v > 0x0F) throw std::invalid_argument("ICS EEPROM bytes hold one nibble (0..15)");
    b.push_back(v);
  }
  return b;
}

Bytes encode_read_id() { return {0xFF, 0x00, 0x00, 0x00}; }

Bytes encode_write_id(int new_id) {
  check_id(new_id);
  return {u8(0xE0 | new_id), 0x01, 0x01, 0x01};
}

std::size_t reply_length(const Bytes& tx) {
  if (tx.empty()) return 0;
  switch (tx[0] & 0xE0) {
    case 0x80:
      return tx.size() == 3 ? 3 : 0;
    case 0xA0:
      if (tx.size() != 2) return 0;
      if (tx[1] == 0x00) return 66;
      if (tx[1] == 0x05) return 4;
      return tx[1] <= 0x04 ? 3 : 0;
    case 0xC0:
      if (tx.size() == 66 && tx[1] == 0x00) return 2;
      return tx.size() == 3 ? 3 : 0;
    case 0xE0:
      return tx.size() == 4 ? 1 : 0;
    default:
      return 0;
  }
}

std::uint8_t position_reply_command(int id, int baud) {
  return id == 0 && baud == kBaudQuirk ? std::uint8_t{0x80} : u8(id);
}

Decoded<int> decode_position_reply(const Bytes& reply, int id, int baud) {
  using D = Decoded<int>;
  if (reply.size() != 3)
    return D::bad(Fault::kBadLength, "expected 3 reply bytes, got " + std::to_string(reply.size()) +
                                         " " + hex_of(reply));
  const std::uint8_t r = reply[0];
  const std::uint8_t want = position_reply_command(id, baud);
  // ID 0 at 115200 answers 0x80 (ICS 2.0 compatible); the masked 0x00 is accepted there too.
  const bool match = r == want || (want == 0x80 && r == 0x00);
  if (!match) {
    if (r == 0x80 && id == 0)
      return D::bad(
          Fault::kWrongCommand,
          "ID 0 answered 80 (MSB set), which only happens at 115200 baud; the port is at " +
              std::to_string(baud));
    if (r == 0x80 && baud == kBaudQuirk)
      return D::bad(Fault::kWrongId, "position reply from ID 0, expected ID " + std::to_string(id));
    if (r > 0x1F)
      return D::bad(Fault::kWrongCommand,
                    "reply command byte " + hex_of({r}) + " is not a position reply");
    return D::bad(Fault::kWrongId, "position reply from ID " + std::to_string(r) +
                                       ", expected ID " + std::to_string(id));
  }
  if ((reply[1] | reply[2]) & 0x80)
    return D::bad(Fault::kBadData, "position bytes " + hex_of(reply) + " have an MSB set");
  return D::good(((reply[1] << 7) & 0x3F80) | (reply[2] & 0x7F));
}

Decoded<int> decode_read_reply(const Bytes& reply, int id, Sub sub) {
  check_id(id);
  if (auto bad = check_param_header<int>(reply, 3, u8(0x20 | id), sub)) return *bad;
  return Decoded<int>::good(reply[2]);
}

Decoded<int> decode_position_read_reply(const Bytes& reply, int id) {
  check_id(id);
  if (auto bad = check_param_header<int>(reply, 4, u8(0x20 | id), Sub::kPosition)) return *bad;
  return Decoded<int>::good(((reply[2] << 7) & 0x3F80) | (reply[3] & 0x7F));
}

Decoded<std::array<std::uint8_t, 64>> decode_eeprom_reply(const Bytes& reply, int id) {
  using A = std::array<std::uint8_t, 64>;
  check_id(id);
  if (auto bad = check_param_header<A>(reply, 66, u8(0x20 | id), Sub::kEeprom)) return *bad;
  A image{};
  std::copy(reply.begin() + 2, reply.end(), image.begin());
  return Decoded<A>::good(image);
}

Decoded<int> decode_write_reply(const Bytes& reply, int id, Sub sub, int value) {
  check_id(id);
  if (auto bad = check_param_header<int>(reply, 3, u8(0x40 | id), sub)) return *bad;
  if (reply[2] != value)
    return Decoded<int>::bad(Fault::kBadData, "servo confirmed value " + std::to_string(reply[2]) +
                                                  ", expected " + std::to_string(value));
  return Decoded<int>::good(reply[2]);
}

Decoded<int> decode_id_reply(const Bytes& reply) {
  if (reply.size() != 1)
    return Decoded<int>::bad(Fault::kBadLength, "expected 1 reply byte to the ID command, got " +
                                                    std::to_string(reply.size()) + " " +
                                                    hex_of(reply));
  if ((reply[0] & 0xE0) != 0xE0)
    return Decoded<int>::bad(Fault::kWrongCommand,
                             "ID reply " + hex_of(reply) + " does not start with bits 111");
  return Decoded<int>::good(reply[0] & 0x1F);
}

namespace {
int nibbles(const std::array<std::uint8_t, 64>& im, int first_1based, int count) {
  int v = 0;
  for (int i = 0; i < count; ++i) v = (v << 4) | im[static_cast<std::size_t>(first_1based - 1 + i)];
  return v;
}
}  // namespace

Decoded<Eeprom> parse_eeprom(const std::array<std::uint8_t, 64>& im) {
  for (std::size_t i = 0; i < im.size(); ++i)
    if (im[i] > 0x0F)
      return Decoded<Eeprom>::bad(
          Fault::kBadData, "EEPROM byte " + std::to_string(i + 1) + " holds more than one nibble");
  if (nibbles(im, 1, 2) != 0x5A)
    return Decoded<Eeprom>::bad(Fault::kBadData, "EEPROM bytes 1-2 are not the fixed 0x5A marker");
  Eeprom e;
  e.stretch_gain = nibbles(im, 3, 2);
  e.speed = nibbles(im, 5, 2);
  e.punch = nibbles(im, 7, 2);
  e.dead_band = nibbles(im, 9, 2);
  e.damping = nibbles(im, 11, 2);
  e.safe_timer = nibbles(im, 13, 2);
  e.flags = nibbles(im, 15, 2);
  e.max_pulse_counts = nibbles(im, 17, 4);
  e.min_pulse_counts = nibbles(im, 21, 4);
  e.baud_code = nibbles(im, 27, 2);
  e.temperature_limit = nibbles(im, 29, 2);
  e.current_limit = nibbles(im, 31, 2);
  e.response = nibbles(im, 51, 2);
  const int off = nibbles(im, 53, 2);
  e.user_offset = off > 127 ? off - 256 : off;
  e.id = nibbles(im, 57, 2);
  return Decoded<Eeprom>::good(e);
}

int baud_from_code(int code) {
  switch (code) {
    case 10:
      return 115200;
    case 1:
      return 625000;
    case 0:
      return 1250000;
    default:
      return 0;
  }
}

}  // namespace mealassist::servo::ics
