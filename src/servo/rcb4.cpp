#include "mealassist/servo/rcb4.hpp"

#include <algorithm>
#include <stdexcept>

namespace mealassist::servo::rcb4 {

bool is_supported_baud(int baud) {
  return std::find(kBaudRates.begin(), kBaudRates.end(), baud) != kBaudRates.end();
}
namespace {

std::uint8_t u8(int v) { return static_cast<std::uint8_t>(v & 0xFF); }

void check_ics_no(int ics_no) {
  if (ics_no < 0 || ics_no > kMaxIcsNo)
    throw std::invalid_argument("RCB-4 ICS number " + std::to_string(ics_no) + " is outside 0..35");
}
void check_range(int v, int lo, int hi, const char* what) {
  if (v < lo || v > hi)
    throw std::invalid_argument(std::string("RCB-4 ") + what + " " + std::to_string(v) +
                                " is outside " + std::to_string(lo) + ".." + std::to_string(hi));
}

std::vector<ServoValue> sorted_unique(std::vector<ServoValue> servos) {
  if (servos.empty()) throw std::invalid_argument("RCB-4 multi-servo command with no servo");
  std::sort(servos.begin(), servos.end(),
            [](const ServoValue& a, const ServoValue& b) { return a.ics_no < b.ics_no; });
  for (std::size_t i = 0; i < servos.size(); ++i) {
    check_ics_no(servos[i].ics_no);
    if (i && servos[i].ics_no == servos[i - 1].ics_no)
      throw std::invalid_argument("RCB-4 multi-servo command names ICS number " +
                                  std::to_string(servos[i].ics_no) + " twice");
  }
  return servos;
}

Bytes mask_bytes(const std::vector<ServoValue>& servos) {
  std::vector<int> nos;
  for (const auto& s : servos) nos.push_back(s.ics_no);
  auto m = servo_mask(nos);
  return Bytes(m.begin(), m.end());
}

std::string hex_of(const Bytes& b) {
  std::string s(1, '[');  // built up piecewise: GCC 12 warns falsely on "[" + str + "]"
  s += to_hex(b);
  s += ']';
  return s;
}

}  // namespace

std::uint8_t checksum(const std::uint8_t* bytes, std::size_t n) {
  unsigned sum = 0;
  for (std::size_t i = 0; i < n; ++i) sum += bytes[i];
  return static_cast<std::uint8_t>(sum & 0xFF);
}
std::uint8_t checksum(const Bytes& bytes) { return checksum(bytes.data(), bytes.size()); }

Bytes make_packet(std::uint8_t cmd, const Bytes& payload) {
  const std::size_t size = payload.size() + 3;
  if (size > kMaxPacket)
    throw std::invalid_argument("RCB-4 packet of " + std::to_string(size) + " bytes exceeds 128");
  Bytes b;
  b.reserve(size);
  b.push_back(static_cast<std::uint8_t>(size));
  b.push_back(cmd);
  b.insert(b.end(), payload.begin(), payload.end());
  b.push_back(checksum(b));
  return b;
}

int ics_number(int id, int sio) {
  check_range(id, 0, kMaxId, "servo ID");
  check_range(sio, 1, 2, "SIO line");
  return id * 2 + (sio - 1);
}

std::uint16_t servo_ram_address(int ics_no, int offset) {
  check_ics_no(ics_no);
  check_range(offset, 0, kServoBlockSize - 1, "servo block offset");
  return static_cast<std::uint16_t>(kServoBlockBase + kServoBlockSize * ics_no + offset);
}

std::array<std::uint8_t, 5> servo_mask(const std::vector<int>& ics_nos) {
  std::array<std::uint8_t, 5> m{};
  for (int n : ics_nos) {
    check_ics_no(n);
    m[static_cast<std::size_t>(n / 8)] |= static_cast<std::uint8_t>(1u << (n % 8));
  }
  return m;
}

Bytes encode_ack_check() { return make_packet(u8(int(Cmd::kAckCheck)), {kAck}); }
Bytes encode_ack_check_short() { return make_packet(u8(int(Cmd::kAckCheck)), {}); }
Bytes encode_version() { return make_packet(u8(int(Cmd::kVersion)), {}); }

Bytes encode_single_servo(int ics_no, int speed_frames, int value) {
  check_ics_no(ics_no);
  check_range(speed_frames, 1, 255, "speed (frames)");
  check_range(value, 0, 0xFFFF, "position value");
  return make_packet(u8(int(Cmd::kSingleServo)),
                     {u8(ics_no), u8(speed_frames), u8(value), u8(value >> 8)});
}

Bytes encode_multi_servo(std::vector<ServoValue> servos, int speed_frames) {
  servos = sorted_unique(std::move(servos));
  check_range(speed_frames, 1, 255, "speed (frames)");
  Bytes p = mask_bytes(servos);
  p.push_back(u8(speed_frames));
  for (const auto& s : servos) {
    check_range(s.value, 0, 0xFFFF, "position value");
    p.push_back(u8(s.value));
    p.push_back(u8(s.value >> 8));
  }
  return make_packet(u8(int(Cmd::kMultiServo)), p);
}

Bytes encode_multi_servo_speeds(std::vector<ServoValue> servos) {
  servos = sorted_unique(std::move(servos));
  Bytes p = mask_bytes(servos);
  for (const auto& s : servos) {
    check_range(s.speed, 1, 255, "speed (frames)");
    check_range(s.value, 0, 0xFFFF, "position value");
    p.push_back(u8(s.speed));
    p.push_back(u8(s.value));
    p.push_back(u8(s.value >> 8));
  }
  return make_packet(u8(int(Cmd::kMultiServoSpeeds)), p);
}

Bytes encode_servo_param(int sub, std::vector<ServoValue> servos) {
  check_range(sub, 1, 2, "parameter sub-command (1 stretch, 2 speed)");
  servos = sorted_unique(std::move(servos));
  Bytes p = mask_bytes(servos);
  p.push_back(u8(sub));
  for (const auto& s : servos) {
    check_range(s.value, 1, 127, "stretch/speed value");
    p.push_back(u8(s.value));
  }
  return make_packet(u8(int(Cmd::kServoParam)), p);
}

Bytes encode_read_ram(std::uint16_t address, int n) {
  check_range(n, 1, kMaxPacket - 3, "read length");
  return make_packet(u8(int(Cmd::kMove)),
                     {kRamToCom, 0x00, 0x00, 0x00, u8(address), u8(address >> 8), u8(n)});
}

Bytes encode_write_ram(std::uint16_t address, const Bytes& data) {
  if (data.empty()) throw std::invalid_argument("RCB-4 RAM write of no bytes");
  Bytes p{kComToRam, u8(address), u8(address >> 8), 0x00};
  p.insert(p.end(), data.begin(), data.end());
  return make_packet(u8(int(Cmd::kMove)), p);
}

Bytes encode_read_device(int offset, int ics_no, int n) {
  check_ics_no(ics_no);
  check_range(offset, 0, kServoBlockSize - 1, "servo block offset");
  check_range(n, 1, kServoBlockSize, "read length");
  return make_packet(u8(int(Cmd::kMove)),
                     {kDeviceToCom, 0x00, 0x00, 0x00, u8(offset), u8(ics_no), u8(n)});
}

Bytes encode_call(std::uint32_t address, std::uint8_t condition) {
  if (address > 0xFFFFFF) throw std::invalid_argument("RCB-4 address above 24 bits");
  return make_packet(
      u8(int(Cmd::kCall)),
      {u8(static_cast<int>(address & 0xFF)), u8(static_cast<int>((address >> 8) & 0xFF)),
       u8(static_cast<int>((address >> 16) & 0xFF)), condition});
}

Bytes encode_jump(std::uint32_t address, std::uint8_t condition) {
  Bytes b = encode_call(address, condition);
  b[1] = u8(int(Cmd::kJump));
  b.back() = checksum(b.data(), b.size() - 1);
  return b;
}

Decoded<Packet> decode_packet(const Bytes& bytes) {
  using D = Decoded<Packet>;
  if (bytes.size() < 3)
    return D::bad(Fault::kBadLength, "packet " + hex_of(bytes) + " is shorter than 3 bytes");
  if (bytes[0] != bytes.size())
    return D::bad(Fault::kBadLength, "SIZE byte says " + std::to_string(bytes[0]) + " but " +
                                         std::to_string(bytes.size()) + " bytes came " +
                                         hex_of(bytes));
  const std::uint8_t want = checksum(bytes.data(), bytes.size() - 1);
  if (bytes.back() != want)
    return D::bad(Fault::kBadChecksum,
                  "checksum of " + hex_of(bytes) + " should be " + to_hex({want}));
  Packet p;
  p.cmd = bytes[1];
  p.payload.assign(bytes.begin() + 2, bytes.end() - 1);
  return D::good(std::move(p));
}

Decoded<bool> decode_ack(const Bytes& reply, std::uint8_t cmd) {
  using D = Decoded<bool>;
  auto p = decode_packet(reply);
  if (!p.ok()) return D::bad(p.fault, p.detail);
  if (p.value->cmd != cmd)
    return D::bad(Fault::kWrongCommand, "reply " + hex_of(reply) + " answers command " +
                                            to_hex({p.value->cmd}) + ", expected " + to_hex({cmd}));
  if (p.value->payload.size() != 1)
    return D::bad(Fault::kBadLength, "ACK/NAK reply " + hex_of(reply) + " should be 4 bytes");
  if (p.value->payload[0] == kNak)
    return D::bad(Fault::kNak, "board answered NAK " + hex_of(reply));
  if (p.value->payload[0] != kAck)
    return D::bad(Fault::kBadData, "reply " + hex_of(reply) + " is neither ACK (06) nor NAK (15)");
  return D::good(true);
}

Decoded<Bytes> decode_read_reply(const Bytes& reply, int n) {
  using D = Decoded<Bytes>;
  auto p = decode_packet(reply);
  if (!p.ok()) return D::bad(p.fault, p.detail);
  if (p.value->cmd != u8(int(Cmd::kMove)))
    return D::bad(Fault::kWrongCommand, "reply " + hex_of(reply) + " is not a MOV (00) answer");
  if (reply.size() == 4 && p.value->payload[0] == kNak && n != 1)
    return D::bad(Fault::kNak, "board answered NAK " + hex_of(reply));
  if (p.value->payload.size() != static_cast<std::size_t>(n))
    return D::bad(Fault::kBadLength, "expected " + std::to_string(n) + " data bytes, got " +
                                         std::to_string(p.value->payload.size()));
  return D::good(p.value->payload);
}

Decoded<int> decode_position_reply(const Bytes& reply) {
  auto d = decode_read_reply(reply, 2);
  if (!d.ok()) return Decoded<int>::bad(d.fault, d.detail);
  const auto raw = static_cast<std::uint16_t>((*d.value)[0] | ((*d.value)[1] << 8));
  return Decoded<int>::good(static_cast<std::int16_t>(raw));
}

Decoded<std::string> decode_version_reply(const Bytes& reply) {
  using D = Decoded<std::string>;
  auto p = decode_packet(reply);
  if (!p.ok()) return D::bad(p.fault, p.detail);
  if (p.value->cmd != u8(int(Cmd::kVersion)))
    return D::bad(Fault::kWrongCommand, "reply " + hex_of(reply) + " is not a version (FD) answer");
  std::string s(p.value->payload.begin(), p.value->payload.end());
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  return D::good(s);
}

}  // namespace mealassist::servo::rcb4
