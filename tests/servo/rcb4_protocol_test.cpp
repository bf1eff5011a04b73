// RCB-4 codec: every byte example of ../shared/KONDO.md section 2 (R1..R22, the ACK forms of
// 2.2, the mask and velocity vectors of section 4), checksums, and rejection of garbage.
#include <gtest/gtest.h>

#include <random>

#include "mealassist/servo/rcb4.hpp"
#include "test_util.hpp"

namespace mealassist::servo {
namespace {
using test::H;

TEST(Rcb4Checksum, IsTheLowByteOfTheSumOfEveryByteBeforeIt) {
  EXPECT_EQ(rcb4::checksum(H("04 FE 06")), 0x08);
  EXPECT_EQ(rcb4::checksum(H("03 FE")), 0x01);
  EXPECT_EQ(rcb4::checksum(H("0A 00 20 00 00 00 00 00 02")), 0x2C);
  EXPECT_EQ(rcb4::checksum(H("FF FF 02")), 0x00);  // wraps
}

TEST(Rcb4Encode, AckCheckR1AndShortFormR2) {
  EXPECT_EQ(rcb4::encode_ack_check(), H("04 FE 06 08"));
  EXPECT_EQ(rcb4::encode_ack_check_short(), H("03 FE 01"));
  EXPECT_TRUE(rcb4::decode_ack(H("04 FE 06 08"), 0xFE).ok());
}

TEST(Rcb4Encode, VersionR3) { EXPECT_EQ(rcb4::encode_version(), H("03 FD 00")); }

TEST(Rcb4Encode, ReadSystemRegisterR4) {
  EXPECT_EQ(rcb4::encode_read_ram(0x0000, 2), H("0A 00 20 00 00 00 00 00 02 2C"));
  const Bytes reply = rcb4::make_packet(0x00, H("11 00"));
  ASSERT_EQ(reply.size(), 5u);  // 05 00 LL HH SUM
  EXPECT_EQ(reply[0], 0x05);
  auto d = rcb4::decode_read_reply(reply, 2);
  ASSERT_TRUE(d.ok()) << d.detail;
  EXPECT_EQ(*d.value, H("11 00"));
}

TEST(Rcb4Encode, StopProgramR5WriteSysRegR7AndR22) {
  EXPECT_EQ(rcb4::encode_write_ram(0x0000, H("21 87 FD 03 00 00 00 00 00 00 00 00")),
            H("13 00 02 00 00 00 21 87 FD 03 00 00 00 00 00 00 00 00 BD"));
  EXPECT_EQ(rcb4::encode_write_ram(0x0000, H("23 87")), H("09 00 02 00 00 00 23 87 B5"));
  EXPECT_EQ(rcb4::encode_write_ram(0x0000, H("11 00")), H("09 00 02 00 00 00 11 00 1C"));
}

TEST(Rcb4Encode, CallMotionR6) {
  EXPECT_EQ(rcb4::encode_call(0x000BB8), H("07 0C B8 0B 00 00 D6"));
  EXPECT_EQ(rcb4::encode_call(0x0BB8 + 100 * 2048), H("07 0C B8 2B 03 00 F9"));
  const Bytes j = rcb4::encode_jump(0x000BB8);
  EXPECT_EQ(j[1], 0x0B);
  EXPECT_TRUE(rcb4::decode_packet(j).ok());
}

TEST(Rcb4Encode, SingleServoR8FreeR10HoldR11) {
  EXPECT_EQ(rcb4::encode_single_servo(0, 30, 7500), H("07 0F 00 1E 4C 1D 9D"));
  EXPECT_EQ(rcb4::encode_single_servo(0, 1, rcb4::kFreeValue), H("07 0F 00 01 00 80 97"));
  EXPECT_EQ(rcb4::encode_single_servo(0, 1, rcb4::kHoldValue), H("07 0F 00 01 FF 7F 95"));
}

TEST(Rcb4Encode, MultiServoR13HoldR14FreeR15) {
  EXPECT_EQ(rcb4::encode_multi_servo({{34, 7500, 0}, {32, 7500, 0}}, 127),
            H("0D 10 00 00 00 00 05 7F 4C 1D 4C 1D 73"));
  EXPECT_EQ(rcb4::encode_multi_servo({{32, rcb4::kHoldValue, 0}}, 127),
            H("0B 10 00 00 00 00 01 7F FF 7F 19"));
  EXPECT_EQ(rcb4::encode_multi_servo({{32, rcb4::kFreeValue, 0}}, 127),
            H("0B 10 00 00 00 00 01 7F 00 80 1B"));
}

TEST(Rcb4Encode, MultiServoSortsByIcsNumberSoValuesFollowTheMask) {
  // KONDO.md pitfall 11: values must come in ascending icsNo order, whatever the caller's order.
  const Bytes b = rcb4::encode_multi_servo({{4, 9000, 0}, {2, 6000, 0}}, 10);
  EXPECT_EQ(b, rcb4::make_packet(0x10, H("14 00 00 00 00 0A 70 17 28 23")));
}

TEST(Rcb4Encode, ParamStretchR17SpeedR18) {
  EXPECT_EQ(rcb4::encode_servo_param(1, {{2, 60, 0}, {0, 60, 0}}),
            H("0B 12 05 00 00 00 00 01 3C 3C 9B"));
  EXPECT_EQ(rcb4::encode_servo_param(2, {{32, 127, 0}}), H("0A 12 00 00 00 00 01 02 7F 9E"));
}

TEST(Rcb4Encode, ReadCurrentPositionR19R20R21) {
  EXPECT_EQ(rcb4::servo_ram_address(0, rcb4::kOffsetCurrentPos), 0x0094);
  EXPECT_EQ(rcb4::servo_ram_address(32, rcb4::kOffsetCurrentPos), 0x0314);
  EXPECT_EQ(rcb4::encode_read_ram(0x0094, 2), H("0A 00 20 00 00 00 94 00 02 C0"));
  EXPECT_EQ(rcb4::encode_read_ram(0x0314, 2), H("0A 00 20 00 00 00 14 03 02 43"));
  EXPECT_EQ(rcb4::encode_read_device(4, 0, 2), H("0A 00 21 00 00 00 04 00 02 31"));
  auto d = rcb4::decode_position_reply(rcb4::make_packet(0x00, H("4C 1D")));
  ASSERT_TRUE(d.ok()) << d.detail;
  EXPECT_EQ(*d.value, 7500);
  EXPECT_EQ(*rcb4::decode_position_reply(rcb4::make_packet(0x00, H("FF FF"))).value,
            -1);  // signed <h
}

TEST(Rcb4Decode, AckFormsOfSection22) {
  const std::pair<const char*, std::uint8_t> acks[] = {
      {"04 00 06 0A", 0x00}, {"04 0F 06 19", 0x0F}, {"04 10 06 1A", 0x10}, {"04 11 06 1B", 0x11},
      {"04 12 06 1C", 0x12}, {"04 0C 06 16", 0x0C}, {"04 FE 06 08", 0xFE}};
  for (const auto& [hex, cmd] : acks) {
    EXPECT_EQ(rcb4::make_packet(cmd, {rcb4::kAck}), H(hex));
    auto d = rcb4::decode_ack(H(hex), cmd);
    EXPECT_TRUE(d.ok()) << hex << ": " << d.detail;
  }
}

TEST(Rcb4Decode, NakIsReportedAsNak) {
  const Bytes nak = rcb4::make_packet(0x0F, {rcb4::kNak});
  EXPECT_EQ(nak, H("04 0F 15 28"));
  auto d = rcb4::decode_ack(nak, 0x0F);
  EXPECT_FALSE(d.ok());
  EXPECT_EQ(d.fault, Fault::kNak);
}

TEST(Rcb4Decode, RejectsGarbageWithAReason) {
  EXPECT_EQ(rcb4::decode_ack(H("04 0F 06 18"), 0x0F).fault, Fault::kBadChecksum);
  EXPECT_EQ(rcb4::decode_ack(H("04 0F 06"), 0x0F).fault, Fault::kBadLength);
  EXPECT_EQ(rcb4::decode_ack(H("05 0F 06 1A"), 0x0F).fault, Fault::kBadLength);
  EXPECT_EQ(rcb4::decode_ack(H("04 10 06 1A"), 0x0F).fault, Fault::kWrongCommand);
  EXPECT_EQ(rcb4::decode_ack(H("04 0F 07 1A"), 0x0F).fault, Fault::kBadData);
  EXPECT_EQ(rcb4::decode_ack(H("05 0F 06 00 1A"), 0x0F).fault, Fault::kBadLength);
  EXPECT_EQ(rcb4::decode_position_reply(H("04 00 06 0A")).fault, Fault::kBadLength);
  EXPECT_EQ(rcb4::decode_position_reply(H("04 00 15 19")).fault, Fault::kNak);
  EXPECT_EQ(rcb4::decode_position_reply(rcb4::make_packet(0x0F, H("4C 1D"))).fault,
            Fault::kWrongCommand);
  auto d = rcb4::decode_packet(H("0A 00 20"));
  EXPECT_EQ(d.fault, Fault::kBadLength);
  EXPECT_NE(d.detail.find("SIZE"), std::string::npos);
}

TEST(Rcb4Decode, VersionReplyIs35Bytes) {
  std::string text = "RCB-4 V1.0      090715";
  text.resize(32, ' ');
  const Bytes reply = rcb4::make_packet(0xFD, Bytes(text.begin(), text.end()));
  EXPECT_EQ(reply.size(), 35u);
  EXPECT_EQ(reply[0], 0x23);
  auto d = rcb4::decode_version_reply(reply);
  ASSERT_TRUE(d.ok()) << d.detail;
  EXPECT_EQ(*d.value, "RCB-4 V1.0      090715");
}

TEST(Rcb4Mask, IoryDoctestVectorIsWrongAndOursIsRight) {
  // KONDO.md section 4: [2,9,16,23,30] -> [4, 2, 129, 64, 0], not iory's [4,2,1,128,64].
  const auto m = rcb4::servo_mask({2, 9, 16, 23, 30});
  EXPECT_EQ(Bytes(m.begin(), m.end()), H("04 02 81 40 00"));
  const auto k = rcb4::servo_mask({0, 35});
  EXPECT_EQ(Bytes(k.begin(), k.end()), H("01 00 00 00 08"));
}

TEST(Rcb4Encode, IndividualSpeedsMatchIoryVelocityPositionVector) {
  // iory asm.py: velocities [100,200,300->255], positions [401,500,600] ->
  // [100,145,1, 200,244,1, 255,88,2] after the 5-byte mask.
  const Bytes b = rcb4::encode_multi_servo_speeds({{0, 401, 100}, {1, 500, 200}, {2, 600, 255}});
  EXPECT_EQ(Bytes(b.begin() + 7, b.end() - 1), H("64 91 01 C8 F4 01 FF 58 02"));
  EXPECT_EQ(b[0], 3 * 3 + 8);
}

TEST(Rcb4IcsNumber, IsIdTimesTwoPlusSioLine) {
  EXPECT_EQ(rcb4::ics_number(16, 1), 32);
  EXPECT_EQ(rcb4::ics_number(17, 1), 34);
  EXPECT_EQ(rcb4::ics_number(1, 2), 3);
  EXPECT_THROW(rcb4::ics_number(18, 1), std::invalid_argument);
  EXPECT_THROW(rcb4::ics_number(1, 3), std::invalid_argument);
}

TEST(Rcb4Encode, RefusesBadArgumentsAndOversizePackets) {
  EXPECT_THROW(rcb4::encode_single_servo(36, 1, 7500), std::invalid_argument);
  EXPECT_THROW(rcb4::encode_single_servo(0, 0, 7500), std::invalid_argument);
  EXPECT_THROW(rcb4::encode_single_servo(0, 256, 7500), std::invalid_argument);
  EXPECT_THROW(rcb4::encode_multi_servo({}, 10), std::invalid_argument);
  EXPECT_THROW(rcb4::encode_multi_servo({{1, 7500, 0}, {1, 7500, 0}}, 10), std::invalid_argument);
  EXPECT_THROW(rcb4::encode_servo_param(3, {{1, 60, 0}}), std::invalid_argument);
  EXPECT_THROW(rcb4::encode_servo_param(1, {{1, 128, 0}}), std::invalid_argument);
  EXPECT_THROW(rcb4::make_packet(0x00, Bytes(126)), std::invalid_argument);
  EXPECT_NO_THROW(rcb4::make_packet(0x00, Bytes(125)));
}

TEST(Rcb4Property, EveryEncodedPacketHasConsistentSizeAndChecksum) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> pos(3500, 11500), frames(1, 255);
  for (int i = 0; i < 500; ++i) {
    std::vector<rcb4::ServoValue> v;
    for (int n = 0; n < 36; ++n)
      if (rng() % 3 == 0) v.push_back({n, pos(rng), frames(rng)});
    if (v.empty()) continue;
    for (const Bytes& b :
         {rcb4::encode_multi_servo(v, frames(rng)), rcb4::encode_multi_servo_speeds(v)}) {
      auto d = rcb4::decode_packet(b);
      ASSERT_TRUE(d.ok()) << d.detail;
      EXPECT_EQ(b[0], b.size());
    }
    EXPECT_EQ(rcb4::encode_multi_servo(v, 1).size(), 2 * v.size() + 9);
    EXPECT_EQ(rcb4::encode_multi_servo_speeds(v).size(), 3 * v.size() + 8);
  }
}

}  // namespace
}  // namespace mealassist::servo
