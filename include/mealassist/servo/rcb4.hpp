// KONDO RCB-4HV COM-port packets (../shared/KONDO.md section 2), byte-exact and pure.
// Packet: SIZE | CMD | payload | SUM, SIZE = total bytes (3..128), SUM = (sum of the bytes
// before it) & 0xFF. Positions are 16-bit little-endian raw counts (7500 centre). Servos are
// addressed by ICS number icsNo = ID*2 + (sio-1) (0..35). Encoders throw std::invalid_argument
// on out-of-range arguments; decoders return the value or the reason a reply was rejected.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "mealassist/servo/protocol.hpp"

namespace mealassist::servo::rcb4 {

inline constexpr int kMaxPacket = 128;  ///< bytes per command (RCB4-FW p.9)
inline constexpr int kMaxIcsNo = 35;
inline constexpr int kMaxId = 17;  ///< servo IDs 0..17 on each SIO line (icsNo = ID*2 + sio-1)
/// The baud rates of the RCB-4HV's COM port (RCB4-FW p.2, p.9; ../shared/KONDO.md 2.1), chosen
/// by bits 6-7 of its system register. The same three as ICS 3.5, but the board's own list.
inline constexpr std::array<int, 3> kBaudRates = {115200, 625000, 1250000};
bool is_supported_baud(int baud);
inline constexpr std::uint8_t kAck = 0x06;
inline constexpr std::uint8_t kNak = 0x15;
inline constexpr std::uint16_t kFreeValue = 0x8000;  ///< single/multi position value: torque off
inline constexpr std::uint16_t kHoldValue =
    0x7FFF;  ///< single/multi position value: hold where it is
inline constexpr std::uint16_t kServoBlockBase = 0x0090;  ///< RAM of servo icsNo at base + 20*icsNo
inline constexpr int kServoBlockSize = 20;
inline constexpr int kOffsetCurrentPos = 4;  ///< +4: measured position (int16 LE)
inline constexpr int kOffsetTargetPos = 6;   ///< +6: output (target) position

/// Command codes used here.
enum class Cmd : std::uint8_t {
  kMove = 0x00,  ///< MOV between RAM / ICS / COM / ROM
  kJump = 0x0B,
  kCall = 0x0C,
  kSingleServo = 0x0F,
  kMultiServo = 0x10,  ///< one speed for all
  kMultiServoSpeeds = 0x11,
  kServoParam = 0x12,  ///< stretch (sub 1) / speed (sub 2)
  kVersion = 0xFD,
  kAckCheck = 0xFE,
};

/// MOV type bytes (destination in bits 5:4, source in 1:0).
inline constexpr std::uint8_t kRamToCom = 0x20;
inline constexpr std::uint8_t kComToRam = 0x02;
inline constexpr std::uint8_t kDeviceToCom = 0x21;

/// Low byte of the sum of `bytes`.
std::uint8_t checksum(const std::uint8_t* bytes, std::size_t n);
std::uint8_t checksum(const Bytes& bytes);
/// SIZE, cmd, payload, SUM. Throws when it would exceed 128 bytes.
Bytes make_packet(std::uint8_t cmd, const Bytes& payload);

/// ICS number of servo `id` (0..17) on SIO line 1 (SIO1-4) or 2 (SIO5-8).
int ics_number(int id, int sio);
/// RAM address of a field of servo icsNo's 20-byte block.
std::uint16_t servo_ram_address(int ics_no, int offset);
/// 5-byte little-endian mask, bit (icsNo % 8) of byte (icsNo / 8).
std::array<std::uint8_t, 5> servo_mask(const std::vector<int>& ics_nos);

/// One servo's target in a multi-servo command.
struct ServoValue {
  int ics_no = 0;
  int value = 0;  ///< position counts (0..0xFFFF on the wire), or a parameter value
  int speed = 0;  ///< only for the 0x11 command: frames 1..255
};

// ---- encoders ----
Bytes encode_ack_check();        ///< 04 FE 06 08
Bytes encode_ack_check_short();  ///< 03 FE 01
Bytes encode_version();          ///< 03 FD 00
/// 07 0F icsNo speed posL posH SUM; speed = interpolation frames 1..255, value 0..0xFFFF.
Bytes encode_single_servo(int ics_no, int speed_frames, int value);
/// 0x10: mask, speed, positions in ascending icsNo order (sorted here).
Bytes encode_multi_servo(std::vector<ServoValue> servos, int speed_frames);
/// 0x11: mask, {speed L H} per servo in ascending icsNo order.
Bytes encode_multi_servo_speeds(std::vector<ServoValue> servos);
/// 0x12: mask, sub (1 stretch, 2 speed), one value 1..127 per servo in ascending icsNo order.
Bytes encode_servo_param(int sub, std::vector<ServoValue> servos);
/// MOV RAM -> COM: 0A 00 20 00 00 00 aL aH n SUM; the reply is n+3 bytes.
Bytes encode_read_ram(std::uint16_t address, int n);
/// MOV COM -> RAM: (n+7) 00 02 aL aH 00 data SUM; the reply is an ACK.
Bytes encode_write_ram(std::uint16_t address, const Bytes& data);
/// MOV ICS -> COM: 0A 00 21 00 00 00 offset icsNo n SUM.
Bytes encode_read_device(int offset, int ics_no, int n);
/// CALL / JUMP: 07 0C aL aM aH cond SUM.
Bytes encode_call(std::uint32_t address, std::uint8_t condition = 0);
Bytes encode_jump(std::uint32_t address, std::uint8_t condition = 0);

// ---- decoders ----
/// A packet split into its parts after checking SIZE and SUM.
struct Packet {
  std::uint8_t cmd = 0;
  Bytes payload;  ///< between CMD and SUM
};
Decoded<Packet> decode_packet(const Bytes& bytes);
/// `04 CMD 06 SUM` -> true; NAK -> fault kNak; anything else -> the reason.
Decoded<bool> decode_ack(const Bytes& reply, std::uint8_t cmd);
/// `n+3 00 data SUM` -> data (answer to encode_read_ram / encode_read_device).
Decoded<Bytes> decode_read_reply(const Bytes& reply, int n);
/// A read of 2 bytes -> signed 16-bit little-endian value.
Decoded<int> decode_position_reply(const Bytes& reply);
/// `23 FD + 32 chars + SUM` -> the version text (trailing spaces trimmed).
Decoded<std::string> decode_version_reply(const Bytes& reply);

}  // namespace mealassist::servo::rcb4
