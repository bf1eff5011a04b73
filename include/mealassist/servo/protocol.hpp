// Shared vocabulary of the servo link: byte frames, the reason a reply was rejected, hex text.
// Pure: no I/O. The ICS 3.5 and RCB-4 codecs (ics.hpp, rcb4.hpp) and the buses use these.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace mealassist::servo {

/// One frame (or any run of bytes) on the serial line.
using Bytes = std::vector<std::uint8_t>;

/// Which wire protocol a port speaks.
enum class Protocol : std::uint8_t {
  kIcs,   ///< KONDO ICS 3.5, servos directly on the bus through a USB-ICS adapter (echo)
  kRcb4,  ///< KONDO RCB-4HV board's COM port (SIZE..SUM packets, ACK/NAK, no echo)
};

/// Why a command did not succeed. kNone means it did.
enum class Fault : std::uint8_t {
  kNone = 0,
  kOutOfSafeRange,   ///< refused before sending: target outside the configured safe range
  kInvalidArgument,  ///< refused before sending: bad ID, speed or parameter
  kTimeout,          ///< nothing came back within the reply timeout (silence)
  kShortReply,       ///< some bytes came back, then silence
  kEchoMismatch,     ///< ICS: the adapter's loop-back did not repeat what was sent
  kBadLength,        ///< a reply whose size field or length is wrong
  kWrongCommand,     ///< a reply to another command
  kWrongId,          ///< a reply from another servo
  kBadChecksum,      ///< RCB-4: SUM does not match
  kBadData,          ///< a data byte that cannot be there (e.g. ICS byte with MSB set)
  kNak,              ///< RCB-4 answered NAK (0x15)
  kUnsupported,      ///< the device does not offer this (e.g. ICS 3.5 position read)
  kPortError,        ///< the serial port failed (unplugged, I/O error)
};

/// Short stable name of a fault ("timeout", "bad checksum", ...).
std::string_view to_string(Fault f);
std::string_view to_string(Protocol p);
/// "ics" / "rcb4" -> protocol; nullopt for anything else.
std::optional<Protocol> parse_protocol(std::string_view text);

/// Outcome of decoding a reply: the value, or the fault and a sentence saying what was wrong.
template <class T>
struct Decoded {
  std::optional<T> value;
  Fault fault = Fault::kNone;
  std::string detail;

  bool ok() const { return value.has_value(); }
  static Decoded good(T v) { return Decoded{std::move(v), Fault::kNone, {}}; }
  static Decoded bad(Fault f, std::string why) { return Decoded{std::nullopt, f, std::move(why)}; }
};

/// "81 3A 4C": upper-case hex bytes separated by single spaces.
std::string to_hex(const Bytes& bytes);
/// Inverse of to_hex (spaces optional, case-insensitive); nullopt on a bad digit or odd count.
std::optional<Bytes> from_hex(std::string_view text);

}  // namespace mealassist::servo
