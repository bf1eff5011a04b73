// KONDO ICS 3.5 wire format (../shared/KONDO.md section 1), byte-exact and pure.
// Frames are CMD (3-bit command + 5-bit ID) | SC | DATA; every byte but the command header
// has MSB 0. Encoders throw std::invalid_argument on an out-of-range argument (a programming
// error: the buses check values first and report a Fault). Decoders take the servo's reply
// WITHOUT the adapter's echo and return the value or the reason it was rejected.
#pragma once

#include <array>
#include <cstdint>

#include "mealassist/servo/protocol.hpp"

namespace mealassist::servo::ics {

inline constexpr int kMaxId = 31;            ///< IDs 0..31
inline constexpr int kMinCounts = 3500;      ///< -135 deg
inline constexpr int kNeutralCounts = 7500;  ///< 0 deg
inline constexpr int kMaxCounts = 11500;     ///< +135 deg
inline constexpr int kFreeCounts = 0;  ///< position 0 = torque off, reply still returns position
inline constexpr int kBaudQuirk =
    115200;  ///< ID 0 at this rate answers the position command with MSB set

/// The three baud rates ICS 3.5 servos offer (ICS35-SW p.10; ../shared/KONDO.md 1.1). The old
/// "ICS USB adapter" (No.01106) only does 115200.
inline constexpr std::array<int, 3> kBaudRates = {115200, 625000, 1250000};
bool is_supported_baud(int baud);

/// Sub-commands (SC) of the parameter read/write commands.
enum class Sub : std::uint8_t {
  kEeprom = 0x00,
  kStretch = 0x01,
  kSpeed = 0x02,
  kCurrent = 0x03,      ///< ICS 3.5+
  kTemperature = 0x04,  ///< ICS 3.5+, smaller = hotter
  kPosition = 0x05,     ///< read only, ICS 3.6+ (an ICS 3.5 servo does not answer)
};

// ---- encoders (the bytes the PC sends) ----
/// `80|id, POS_H, POS_L` with pos in kMinCounts..kMaxCounts.
Bytes encode_position(int id, int counts);
/// `80|id, 00, 00`: torque off; the reply carries the current position.
Bytes encode_free(int id);
/// `A0|id, SC`.
Bytes encode_read(int id, Sub sub);
/// `C0|id, SC, value` for stretch/speed/temperature limit (1..127) or current limit (1..63).
Bytes encode_write(int id, Sub sub, int value);
/// `C0|id, 00, 64 EEPROM bytes` (each byte one nibble, 0..15).
Bytes encode_write_eeprom(int id, const std::array<std::uint8_t, 64>& eeprom);
/// `FF 00 00 00`: read the ID (only one servo may be on the bus).
Bytes encode_read_id();
/// `E0|new_id, 01, 01, 01`: set the ID of every servo on the bus (connect only one).
Bytes encode_write_id(int new_id);

/// The number of reply bytes (after the echo) a servo sends for this frame, 0 if unknown.
std::size_t reply_length(const Bytes& tx);

/// R_CMD the servo answers a position command with: `id`, or 0x80 for ID 0 at 115200 baud
/// (the ICS 2.0 compatibility quirk, ICS35-SW p.12).
std::uint8_t position_reply_command(int id, int baud);

// ---- decoders (the servo's reply, echo removed) ----
/// `R_CMD TCH_H TCH_L` -> current position in counts. At 115200 ID 0 may answer 0x80.
Decoded<int> decode_position_reply(const Bytes& reply, int id, int baud);
/// `20|id SC V` -> V (stretch, speed, current, temperature).
Decoded<int> decode_read_reply(const Bytes& reply, int id, Sub sub);
/// `20|id 05 POS_H POS_L` -> position (ICS 3.6).
Decoded<int> decode_position_read_reply(const Bytes& reply, int id);
/// `20|id 00 + 64 bytes` -> the EEPROM image.
Decoded<std::array<std::uint8_t, 64>> decode_eeprom_reply(const Bytes& reply, int id);
/// `40|id SC V` -> V (a write of stretch/speed/current/temperature is answered with its value).
Decoded<int> decode_write_reply(const Bytes& reply, int id, Sub sub, int value);
/// `E0|id` -> id (the only reply whose MSB is kept).
Decoded<int> decode_id_reply(const Bytes& reply);

/// Fields of the 64-byte EEPROM image (KONDO.md 1.7); each field is nibbles, high first.
struct Eeprom {
  int stretch_gain = 0;  ///< 2..254 (twice the wire stretch)
  int speed = 0;         ///< 1..127
  int punch = 0;         ///< 0..10
  int dead_band = 0;     ///< 0..5
  int damping = 0;       ///< 1..255
  int safe_timer = 0;    ///< 10..255
  int flags =
      0;  ///< bytes 15-16: b0 reverse, b1 free, b2 fixed 1, b3 PWMINH, b4 rotation, b7 slave
  int max_pulse_counts = 0;   ///< 3500..11500
  int min_pulse_counts = 0;   ///< 3500..11500
  int baud_code = 0;          ///< 10 = 115200, 1 = 625000, 0 = 1250000
  int temperature_limit = 0;  ///< 1..127
  int current_limit = 0;      ///< 1..63
  int response = 0;           ///< 1..5
  int user_offset = 0;        ///< signed 8-bit
  int id = 0;                 ///< 0..31
};
/// Parses the nibble image; rejects a byte above 0x0F or a missing 0x5A marker.
Decoded<Eeprom> parse_eeprom(const std::array<std::uint8_t, 64>& image);
/// Baud code of the EEPROM (10, 1, 0) -> bits per second; 0 when unknown.
int baud_from_code(int code);

}  // namespace mealassist::servo::ics
