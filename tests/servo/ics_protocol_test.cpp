// ICS 3.5 codec: every worked example of ../shared/KONDO.md section 1.9 (and the prose
// examples around it), the ID-0-at-115200 quirk, and rejection of garbage with a reason.
#include <gtest/gtest.h>

#include <random>

#include "mealassist/servo/ics.hpp"
#include "test_util.hpp"

namespace mealassist::servo {
namespace {
using test::H;

TEST(IcsEncode, PositionId1To7500MatchesManualExample1) {
  EXPECT_EQ(ics::encode_position(1, 7500), H("81 3A 4C"));
}

TEST(IcsDecode, PositionReplyOfExample1GivesCurrentPosition) {
  auto d = ics::decode_position_reply(H("01 3A 4C"), 1, 115200);
  ASSERT_TRUE(d.ok()) << d.detail;
  EXPECT_EQ(*d.value, 7500);
}

TEST(IcsEncode, ReadStretchId1MatchesManualExample2) {
  EXPECT_EQ(ics::encode_read(1, ics::Sub::kStretch), H("A1 01"));
  auto d = ics::decode_read_reply(H("21 01 1E"), 1, ics::Sub::kStretch);
  ASSERT_TRUE(d.ok()) << d.detail;
  EXPECT_EQ(*d.value, 30);
}

TEST(IcsEncode, WriteSpeedId10MatchesManualExample3) {
  EXPECT_EQ(ics::encode_write(10, ics::Sub::kSpeed, 100), H("CA 02 64"));
  auto d = ics::decode_write_reply(H("4A 02 64"), 10, ics::Sub::kSpeed, 100);
  ASSERT_TRUE(d.ok()) << d.detail;
  EXPECT_EQ(*d.value, 100);
}

TEST(IcsEncode, ReadIdMatchesManualExample4AndF4MeansId20) {
  EXPECT_EQ(ics::encode_read_id(), H("FF 00 00 00"));
  auto d = ics::decode_id_reply(H("F4"));
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(*d.value, 20);
  // The manual's prose says 25 -> F3, which is wrong: 25 is F9.
  EXPECT_EQ(*ics::decode_id_reply(H("F9")).value, 25);
}

TEST(IcsEncode, WriteId20MatchesManualExample5) {
  EXPECT_EQ(ics::encode_write_id(20), H("F4 01 01 01"));
  EXPECT_EQ(ics::reply_length(H("F4 01 01 01")), 1u);
}

TEST(IcsQuirk, Id0At115200AnswersWithMsbSetExample6) {
  EXPECT_EQ(ics::encode_position(0, 7500), H("80 3A 4C"));
  EXPECT_EQ(ics::position_reply_command(0, 115200), 0x80);
  EXPECT_EQ(ics::position_reply_command(0, 625000), 0x00);
  EXPECT_EQ(ics::position_reply_command(0, 1250000), 0x00);
  EXPECT_EQ(ics::position_reply_command(5, 115200), 0x05);
  auto at115 = ics::decode_position_reply(H("80 3A 4C"), 0, 115200);
  ASSERT_TRUE(at115.ok()) << at115.detail;
  EXPECT_EQ(*at115.value, 7500);
  // The masked form is accepted at 115200 too; the quirk's form is not at the other rates.
  EXPECT_TRUE(ics::decode_position_reply(H("00 3A 4C"), 0, 115200).ok());
  EXPECT_TRUE(ics::decode_position_reply(H("00 3A 4C"), 0, 625000).ok());
  auto at625 = ics::decode_position_reply(H("80 3A 4C"), 0, 625000);
  EXPECT_FALSE(at625.ok());
  EXPECT_EQ(at625.fault, Fault::kWrongCommand);
  EXPECT_NE(at625.detail.find("115200"), std::string::npos);
}

TEST(IcsQuirk, OnlyId0GetsTheMsbExceptionAnId1ReplyWithMsbIsRejected) {
  auto d = ics::decode_position_reply(H("81 3A 4C"), 1, 115200);
  EXPECT_FALSE(d.ok());
  EXPECT_EQ(d.fault, Fault::kWrongCommand);
  // An ID-0 reply (80 at 115200) while waiting for ID 5 is a reply from another servo.
  EXPECT_EQ(ics::decode_position_reply(H("80 3A 4C"), 5, 115200).fault, Fault::kWrongId);
}

TEST(IcsEncode, LimitsOfTheRangeMatchComputedExamples7And8) {
  EXPECT_EQ(ics::encode_position(5, 3500), H("85 1B 2C"));
  EXPECT_EQ(ics::encode_position(5, 11500), H("85 59 6C"));
  EXPECT_EQ(ics::encode_position(0, 5500), H("80 2A 7C"));
  EXPECT_EQ(*ics::decode_position_reply(H("05 1B 2C"), 5, 625000).value, 3500);
  EXPECT_EQ(*ics::decode_position_reply(H("05 59 6C"), 5, 625000).value, 11500);
}

TEST(IcsEncode, ManualDecodeOf7500IsPosH3APosL4C) {
  const Bytes b = ics::encode_position(1, 7500);
  EXPECT_EQ(b[1], 0x3A);
  EXPECT_EQ(b[2], 0x4C);
  EXPECT_EQ((b[1] << 7) | b[2], 7500);
}

TEST(IcsEncode, FreeIsPositionZeroExample12) {
  EXPECT_EQ(ics::encode_free(3), H("83 00 00"));
  auto d = ics::decode_position_reply(H("03 3A 4C"), 3, 115200);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(*d.value, 7500);
}

TEST(IcsEncode, Ics36PositionReadExample13) {
  EXPECT_EQ(ics::encode_read(1, ics::Sub::kPosition), H("A1 05"));
  EXPECT_EQ(ics::reply_length(H("A1 05")), 4u);
  auto d = ics::decode_position_read_reply(H("21 05 3A 4C"), 1);
  ASSERT_TRUE(d.ok()) << d.detail;
  EXPECT_EQ(*d.value, 7500);
}

TEST(IcsEncode, ParameterWritesExamples14To16) {
  EXPECT_EQ(ics::encode_write(0, ics::Sub::kStretch, 90), H("C0 01 5A"));
  EXPECT_EQ(ics::encode_write(0, ics::Sub::kCurrent, 20), H("C0 03 14"));
  EXPECT_EQ(ics::encode_write(0, ics::Sub::kTemperature, 80), H("C0 04 50"));
  EXPECT_TRUE(ics::decode_write_reply(H("40 01 5A"), 0, ics::Sub::kStretch, 90).ok());
  EXPECT_TRUE(ics::decode_write_reply(H("40 03 14"), 0, ics::Sub::kCurrent, 20).ok());
  EXPECT_TRUE(ics::decode_write_reply(H("40 04 50"), 0, ics::Sub::kTemperature, 80).ok());
}

TEST(IcsEncode, EepromReadExample17Is68BytesWithEcho) {
  EXPECT_EQ(ics::encode_read(0, ics::Sub::kEeprom), H("A0 00"));
  EXPECT_EQ(ics::reply_length(H("A0 00")), 66u);  // + 2 echo = 68
  Bytes reply = H("20 00");
  std::array<std::uint8_t, 64> im{};
  im[0] = 0x5;
  im[1] = 0xA;
  reply.insert(reply.end(), im.begin(), im.end());
  auto d = ics::decode_eeprom_reply(reply, 0);
  ASSERT_TRUE(d.ok()) << d.detail;
  EXPECT_EQ((*d.value)[1], 0xA);
}

TEST(IcsEncode, ReplyLengthsMatchTheEchoPlusReplyCountsOfTheSources) {
  // iory-rcb4 ics.py: get ID 4+1, set angle 3+3, get speed 2+3, read EEPROM 2+66, write 66+2.
  EXPECT_EQ(ics::reply_length(ics::encode_read_id()), 1u);
  EXPECT_EQ(ics::reply_length(ics::encode_position(1, 7500)), 3u);
  EXPECT_EQ(ics::reply_length(ics::encode_read(1, ics::Sub::kSpeed)), 3u);
  std::array<std::uint8_t, 64> im{};
  EXPECT_EQ(ics::reply_length(ics::encode_write_eeprom(1, im)), 2u);
  EXPECT_EQ(ics::encode_write_eeprom(1, im).size(), 66u);
}

TEST(IcsEncode, RefusesOutOfRangeArguments) {
  EXPECT_THROW(ics::encode_position(1, 3499), std::invalid_argument);
  EXPECT_THROW(ics::encode_position(1, 11501), std::invalid_argument);
  EXPECT_THROW(ics::encode_position(32, 7500), std::invalid_argument);
  EXPECT_THROW(ics::encode_position(-1, 7500), std::invalid_argument);
  EXPECT_THROW(ics::encode_write(1, ics::Sub::kSpeed, 0), std::invalid_argument);
  EXPECT_THROW(ics::encode_write(1, ics::Sub::kSpeed, 128), std::invalid_argument);
  EXPECT_THROW(ics::encode_write(1, ics::Sub::kCurrent, 64), std::invalid_argument);
  EXPECT_THROW(ics::encode_write(1, ics::Sub::kPosition, 1), std::invalid_argument);
  std::array<std::uint8_t, 64> im{};
  im[3] = 0x10;
  EXPECT_THROW(ics::encode_write_eeprom(1, im), std::invalid_argument);
}

TEST(IcsDecode, RejectsGarbageWithAReason) {
  struct Case {
    const char* reply;
    Fault fault;
  } cases[] = {
      {"01 3A", Fault::kBadLength},        // short
      {"01 3A 4C 00", Fault::kBadLength},  // long
      {"02 3A 4C", Fault::kWrongId},       // another servo
      {"21 3A 4C", Fault::kWrongCommand},  // a parameter reply
      {"01 BA 4C", Fault::kBadData},       // MSB in data
      {"01 3A CC", Fault::kBadData},
  };
  for (const auto& c : cases) {
    auto d = ics::decode_position_reply(H(c.reply), 1, 115200);
    EXPECT_FALSE(d.ok()) << c.reply;
    EXPECT_EQ(d.fault, c.fault) << c.reply << ": " << d.detail;
    EXPECT_FALSE(d.detail.empty()) << c.reply;
  }
  EXPECT_EQ(ics::decode_read_reply(H("21 02 1E"), 1, ics::Sub::kStretch).fault,
            Fault::kWrongCommand);
  EXPECT_EQ(ics::decode_read_reply(H("22 01 1E"), 1, ics::Sub::kStretch).fault, Fault::kWrongId);
  EXPECT_EQ(ics::decode_read_reply(H("21 01 9E"), 1, ics::Sub::kStretch).fault, Fault::kBadData);
  EXPECT_EQ(ics::decode_write_reply(H("4A 02 63"), 10, ics::Sub::kSpeed, 100).fault,
            Fault::kBadData);
  EXPECT_EQ(ics::decode_id_reply(H("74")).fault, Fault::kWrongCommand);
  EXPECT_EQ(ics::decode_id_reply(H("F4 F4")).fault, Fault::kBadLength);
}

TEST(IcsProperty, EveryPositionRoundTripsForEveryIdAndBaud) {
  std::mt19937 rng(20261213);
  std::uniform_int_distribution<int> pos(ics::kMinCounts, ics::kMaxCounts), id(0, ics::kMaxId);
  for (int i = 0; i < 2000; ++i) {
    const int p = pos(rng), n = id(rng);
    const int baud = ics::kBaudRates[static_cast<std::size_t>(i) % 3];
    Bytes tx = ics::encode_position(n, p);
    ASSERT_EQ(tx.size(), 3u);
    EXPECT_EQ(tx[0] & 0x1F, n);
    EXPECT_EQ(tx[1] & 0x80, 0);
    EXPECT_EQ(tx[2] & 0x80, 0);
    Bytes reply{ics::position_reply_command(n, baud), tx[1], tx[2]};
    auto d = ics::decode_position_reply(reply, n, baud);
    ASSERT_TRUE(d.ok()) << d.detail;
    EXPECT_EQ(*d.value, p);
  }
}

TEST(IcsEeprom, ParsesTheDefaultImageOfTheSources) {
  // Default values of longjie's test_ics.cpp: stretch 60, punch 1, dead band 2, damping 40,
  // safe timer 250, max 11500, min 3500, baud 10, temp 80, current 63, response 3, offset 0.
  std::array<std::uint8_t, 64> im{};
  auto put = [&](int first, int count, int value) {
    for (int i = count - 1; i >= 0; --i, value >>= 4)
      im[static_cast<std::size_t>(first - 1 + i)] = value & 0xF;
  };
  put(1, 2, 0x5A);
  put(3, 2, 60);
  put(5, 2, 127);
  put(7, 2, 1);
  put(9, 2, 2);
  put(11, 2, 40);
  put(13, 2, 250);
  put(17, 4, 11500);
  put(21, 4, 3500);
  put(27, 2, 10);
  put(29, 2, 80);
  put(31, 2, 63);
  put(51, 2, 3);
  put(53, 2, 255);
  put(57, 2, 7);
  auto d = ics::parse_eeprom(im);
  ASSERT_TRUE(d.ok()) << d.detail;
  EXPECT_EQ(d.value->stretch_gain, 60);
  EXPECT_EQ(d.value->speed, 127);
  EXPECT_EQ(d.value->punch, 1);
  EXPECT_EQ(d.value->dead_band, 2);
  EXPECT_EQ(d.value->damping, 40);
  EXPECT_EQ(d.value->safe_timer, 250);
  EXPECT_EQ(d.value->max_pulse_counts, 11500);
  EXPECT_EQ(d.value->min_pulse_counts, 3500);
  EXPECT_EQ(ics::baud_from_code(d.value->baud_code), 115200);
  EXPECT_EQ(d.value->temperature_limit, 80);
  EXPECT_EQ(d.value->current_limit, 63);
  EXPECT_EQ(d.value->response, 3);
  EXPECT_EQ(d.value->user_offset, -1);  // 255 = -1
  EXPECT_EQ(d.value->id, 7);
  im[0] = 0x4;
  EXPECT_EQ(ics::parse_eeprom(im).fault, Fault::kBadData);
  im[0] = 0x15;
  EXPECT_EQ(ics::parse_eeprom(im).fault, Fault::kBadData);
}

TEST(Hex, RoundTripsAndRejectsBadDigits) {
  EXPECT_EQ(to_hex(H("81 3a 4c")), "81 3A 4C");
  EXPECT_EQ(*from_hex("813A4C"), H("81 3A 4C"));
  EXPECT_FALSE(from_hex("81 3").has_value());
  EXPECT_FALSE(from_hex("8 13").has_value());
  EXPECT_FALSE(from_hex("zz").has_value());
}

}  // namespace
}  // namespace mealassist::servo
