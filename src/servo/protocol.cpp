#include "mealassist/servo/protocol.hpp"

#include <cctype>

namespace mealassist::servo {

std::string_view to_string(Fault f) {
  switch (f) {
    case Fault::kNone:
      return "ok";
    case Fault::kOutOfSafeRange:
      return "outside the safe range";
    case Fault::kInvalidArgument:
      return "invalid argument";
    case Fault::kTimeout:
      return "no reply (timeout)";
    case Fault::kShortReply:
      return "short reply";
    case Fault::kEchoMismatch:
      return "echo mismatch";
    case Fault::kBadLength:
      return "bad length";
    case Fault::kWrongCommand:
      return "wrong command in reply";
    case Fault::kWrongId:
      return "reply from another servo";
    case Fault::kBadChecksum:
      return "bad checksum";
    case Fault::kBadData:
      return "bad data byte";
    case Fault::kNak:
      return "NAK";
    case Fault::kUnsupported:
      return "not supported by the device";
    case Fault::kPortError:
      return "serial port error";
  }
  return "unknown fault";
}

std::string_view to_string(Protocol p) {
  switch (p) {
    case Protocol::kIcs:
      return "ics";
    case Protocol::kRcb4:
      return "rcb4";
  }
  return "unknown protocol";
}

std::optional<Protocol> parse_protocol(std::string_view text) {
  if (text == "ics") return Protocol::kIcs;
  if (text == "rcb4") return Protocol::kRcb4;
  return std::nullopt;
}

std::string to_hex(const Bytes& bytes) {
  static const char* kDigits = "0123456789ABCDEF";
  std::string s;
  s.reserve(bytes.size() * 3);
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    if (i) s += ' ';
    s += kDigits[bytes[i] >> 4];
    s += kDigits[bytes[i] & 0x0F];
  }
  return s;
}

std::optional<Bytes> from_hex(std::string_view text) {
  Bytes out;
  int nibble = -1;
  for (char c : text) {
    if (c == ' ' || c == '\t' || c == '\n') {
      if (nibble >= 0) return std::nullopt;  // a lone digit before a separator
      continue;
    }
    int v;
    if (c >= '0' && c <= '9')
      v = c - '0';
    else if (c >= 'a' && c <= 'f')
      v = c - 'a' + 10;
    else if (c >= 'A' && c <= 'F')
      v = c - 'A' + 10;
    else
      return std::nullopt;
    if (nibble < 0) {
      nibble = v;
    } else {
      out.push_back(static_cast<std::uint8_t>(nibble << 4 | v));
      nibble = -1;
    }
  }
  if (nibble >= 0) return std::nullopt;
  return out;
}

}  // namespace mealassist::servo
