// The simulated hardware without a pty: the bytes it answers, how it moves over (given) time,
// and the faults it injects.
#include <gtest/gtest.h>

#include "mealassist/servo/ics.hpp"
#include "mealassist/servo/rcb4.hpp"
#include "mealassist/servo/sim_board.hpp"
#include "test_util.hpp"

namespace mealassist::servo {
namespace {
using test::H;

Bytes all(const std::vector<SimDevice::Output>& outs) {
  Bytes b;
  for (const auto& o : outs) b.insert(b.end(), o.bytes.begin(), o.bytes.end());
  return b;
}

SimConfig ics_config(std::vector<int> ids = {1, 2, 3}, int baud = 115200) {
  SimConfig c;
  c.protocol = Protocol::kIcs;
  c.ids = std::move(ids);
  c.baud = baud;
  return c;
}
SimConfig rcb4_config() {
  SimConfig c;
  c.protocol = Protocol::kRcb4;
  return c;
}

TEST(SimIcs, EchoesTheFrameThenAnswersLikeManualExample1) {
  SimDevice d(ics_config());
  EXPECT_EQ(all(d.feed(H("81 3A 4C"), 0.0)), H("81 3A 4C 01 3A 4C"));
}

TEST(SimIcs, Id0At115200AnswersWithMsbSetAndNotAtOtherRates) {
  SimDevice a(ics_config({0}, 115200));
  EXPECT_EQ(all(a.feed(H("80 3A 4C"), 0.0)), H("80 3A 4C 80 3A 4C"));
  SimDevice b(ics_config({0}, 1250000));
  EXPECT_EQ(all(b.feed(H("80 3A 4C"), 0.0)), H("80 3A 4C 00 3A 4C"));
}

TEST(SimIcs, AssemblesFramesSplitAcrossReadsAndSkipsStrayBytes) {
  SimDevice d(ics_config());
  EXPECT_EQ(all(d.feed(H("3A 81"), 0.0)), H("3A 81"));  // only the echo so far
  EXPECT_EQ(all(d.feed(H("3A"), 0.001)), H("3A"));
  EXPECT_EQ(all(d.feed(H("4C"), 0.002)), H("4C 01 3A 4C"));
  EXPECT_EQ(d.frames().size(), 1u);
}

TEST(SimIcs, DropsAPartialFrameAfterAPause) {
  SimDevice d(ics_config());
  d.feed(H("81 3A"), 0.0);
  EXPECT_EQ(all(d.feed(H("4C"), 0.2)), H("4C"));  // the stale half frame was dropped: no reply
  EXPECT_TRUE(d.frames().empty());
}

TEST(SimIcs, MovesAtTheServoSpeedOverTime) {
  SimConfig c = ics_config();
  c.max_rate_counts_per_s = 8000;
  SimDevice d(c);
  d.feed(ics::encode_position(1, 9500), 0.0);
  EXPECT_FALSE(d.is_free(1));
  EXPECT_EQ(d.position(1, 0.0), 7500);
  EXPECT_EQ(d.position(1, 0.1), 8300);
  EXPECT_EQ(d.position(1, 0.25), 9500);
  EXPECT_EQ(d.position(1, 5.0), 9500);
  // Speed parameter 64 of 127 halves the rate; the reply reports where the servo is now.
  d.feed(ics::encode_write(1, ics::Sub::kSpeed, 127 / 2 + 1), 1.0);
  EXPECT_EQ(d.speed(1), 64);
  auto out = d.feed(ics::encode_position(1, 7500), 1.0);
  EXPECT_EQ(Bytes(out.back().bytes), H("01 4A 1C"));  // 9500 = 74*128 + 28
  EXPECT_EQ(d.position(1, 1.1), 9500 - static_cast<int>(8000 * 64 / 127.0 * 0.1 + 0.5));
}

TEST(SimIcs, FreeStopsWhereTheServoIsAndReportsIt) {
  SimConfig c = ics_config();
  c.max_rate_counts_per_s = 1000;
  SimDevice d(c);
  d.feed(ics::encode_position(2, 8500), 0.0);
  auto out = d.feed(ics::encode_free(2), 0.5);  // halfway: 8000
  EXPECT_EQ(out.back().bytes, H("02 3E 40"));   // 8000 = 62*128 + 64
  EXPECT_TRUE(d.is_free(2));
  EXPECT_EQ(d.position(2, 3.0), 8000);
}

TEST(SimIcs, ClampsToItsPulseLimitsButRecordsTheFrame) {
  SimDevice d(ics_config());
  d.feed(H("81 10 00"), 0.0);  // 2048: below 3500
  EXPECT_EQ(d.target(1), 3500);
  ASSERT_EQ(d.frames().size(), 1u);
  EXPECT_EQ(d.frames()[0], H("81 10 00"));
}

TEST(SimIcs, AnswersParameterIdAndEepromCommands) {
  SimDevice d(ics_config({1}));
  EXPECT_EQ(all(d.feed(H("A1 01"), 0)), H("A1 01 21 01 1E"));  // stretch 30 as in the manual
  EXPECT_EQ(all(d.feed(H("C1 02 64"), 0)), H("C1 02 64 41 02 64"));
  EXPECT_EQ(all(d.feed(H("FF 00 00 00"), 0)), H("FF 00 00 00 E1"));
  EXPECT_EQ(all(d.feed(H("F4 01 01 01"), 0)), H("F4 01 01 01 F4"));
  EXPECT_EQ(all(d.feed(H("FF 00 00 00"), 0)), H("FF 00 00 00 F4"));  // now ID 20
  auto out = all(d.feed(H("B4 00"), 0));
  ASSERT_EQ(out.size(), 68u);
  std::array<std::uint8_t, 64> im{};
  std::copy(out.begin() + 4, out.end(), im.begin());
  auto e = ics::parse_eeprom(im);
  ASSERT_TRUE(e.ok()) << e.detail;
  EXPECT_EQ(e.value->id, 20);
  EXPECT_EQ(e.value->max_pulse_counts, 11500);
}

TEST(SimIcs, Ics35ModeDoesNotAnswerThePositionRead) {
  SimConfig c = ics_config();
  c.ics36_position_read = false;
  SimDevice d(c);
  EXPECT_EQ(all(d.feed(H("A1 05"), 0)), H("A1 05"));  // echo only
  SimDevice d36(ics_config());
  EXPECT_EQ(all(d36.feed(H("A1 05"), 0)), H("A1 05 21 05 3A 4C"));
}

TEST(SimFaults, EachKindChangesTheReplyAsDocumented) {
  const Bytes tx = H("81 3A 4C");
  {
    SimDevice d(ics_config());
    d.inject({SimFaultKind::kSilence, 1});
    EXPECT_EQ(all(d.feed(tx, 0)), tx);                      // echo, no reply
    EXPECT_EQ(all(d.feed(tx, 0)), H("81 3A 4C 01 3A 4C"));  // cleared after one reply
  }
  {
    SimDevice d(ics_config());
    d.inject({SimFaultKind::kBadChecksum, -1});
    auto r = all(d.feed(tx, 0));
    EXPECT_EQ(r, H("81 3A 4C 01 3A CC"));
    EXPECT_EQ(ics::decode_position_reply(Bytes(r.begin() + 3, r.end()), 1, 115200).fault,
              Fault::kBadData);
  }
  {
    SimDevice d(ics_config());
    d.inject({SimFaultKind::kGarbage, -1});
    for (int i = 0; i < 50; ++i) {
      auto r = all(d.feed(tx, 0));
      EXPECT_FALSE(ics::decode_position_reply(Bytes(r.begin() + 3, r.begin() + 6), 1, 115200).ok());
    }
  }
  {
    SimDevice d(ics_config());
    d.inject({SimFaultKind::kLate, 1, -1, std::chrono::milliseconds(300)});
    auto out = d.feed(tx, 1.0);
    ASSERT_EQ(out.size(), 2u);
    EXPECT_DOUBLE_EQ(out[0].at_s, 1.0);  // the echo is immediate
    EXPECT_NEAR(out[1].at_s, 1.3, 1e-9);
  }
  {
    SimDevice d(ics_config());
    d.inject({SimFaultKind::kDeadServo, -1, 2});
    EXPECT_EQ(all(d.feed(H("82 3A 4C"), 0)), H("82 3A 4C"));
    EXPECT_TRUE(d.is_free(2));  // and it did not obey
    EXPECT_EQ(all(d.feed(tx, 0)), H("81 3A 4C 01 3A 4C"));
    d.clear_faults();
    EXPECT_EQ(all(d.feed(H("82 3A 4C"), 0)), H("82 3A 4C 02 3A 4C"));
  }
  {
    SimDevice d(ics_config());
    d.inject({SimFaultKind::kSilence, -1, 3});  // only servo 3's replies
    EXPECT_EQ(all(d.feed(tx, 0)).size(), 6u);
    EXPECT_EQ(all(d.feed(H("83 3A 4C"), 0)).size(), 3u);
  }
}

TEST(SimRcb4, AnswersAckVersionAndMovesOverTheCommandedFrames) {
  SimDevice d(rcb4_config());  // servos 1,2,3 on SIO1-4 = icsNo 2,4,6; 10 ms cycle
  EXPECT_EQ(all(d.feed(H("04 FE 06 08"), 0)), H("04 FE 06 08"));
  EXPECT_EQ(all(d.feed(H("03 FE 01"), 0)), H("04 FE 06 08"));
  auto v = rcb4::decode_version_reply(all(d.feed(rcb4::encode_version(), 0)));
  ASSERT_TRUE(v.ok()) << v.detail;
  EXPECT_NE(v.value->find("RCB-4"), std::string::npos);
  // 50 frames x 10 ms = 0.5 s for 1000 counts.
  EXPECT_EQ(all(d.feed(rcb4::encode_single_servo(2, 50, 8500), 0)), H("04 0F 06 19"));
  EXPECT_EQ(d.position(1, 0.25), 8000);
  EXPECT_EQ(d.position(1, 0.5), 8500);
  auto pos = rcb4::decode_position_reply(all(d.feed(H("0A 00 20 00 00 00 BC 00 02 E8"), 0.25)));
  ASSERT_TRUE(pos.ok()) << pos.detail;  // 0x90 + 20*2 + 4 = 0xBC
  EXPECT_EQ(*pos.value, 8000);
  auto dev = rcb4::decode_position_reply(all(d.feed(rcb4::encode_read_device(4, 2, 2), 0.5)));
  ASSERT_TRUE(dev.ok()) << dev.detail;
  EXPECT_EQ(*dev.value, 8500);
}

TEST(SimRcb4, MultiFreeHoldAndParameterCommands) {
  SimDevice d(rcb4_config());
  EXPECT_EQ(all(d.feed(rcb4::encode_multi_servo({{2, 9000, 0}, {4, 6000, 0}}, 1), 0)),
            H("04 10 06 1A"));
  EXPECT_EQ(d.target(1), 9000);
  EXPECT_EQ(d.target(2), 6000);
  EXPECT_EQ(all(d.feed(rcb4::encode_single_servo(4, 1, rcb4::kFreeValue), 0.05)), H("04 0F 06 19"));
  EXPECT_TRUE(d.is_free(2));
  EXPECT_EQ(all(d.feed(rcb4::encode_single_servo(4, 1, rcb4::kHoldValue), 0.1)), H("04 0F 06 19"));
  EXPECT_FALSE(d.is_free(2));
  EXPECT_EQ(all(d.feed(rcb4::encode_servo_param(2, {{6, 40, 0}}), 0)), H("04 12 06 1C"));
  EXPECT_EQ(d.speed(3), 40);
  EXPECT_EQ(all(d.feed(rcb4::encode_write_ram(0x0400, H("01 02")), 0)), H("04 00 06 0A"));
  EXPECT_EQ(all(d.feed(rcb4::encode_read_ram(0x0400, 2), 0)), rcb4::make_packet(0x00, H("01 02")));
}

TEST(SimRcb4, NaksBadChecksumsUnknownCommandsAndMissingOrDeadServos) {
  SimDevice d(rcb4_config());
  EXPECT_EQ(all(d.feed(H("07 0F 02 01 4C 1D 00"), 0)), H("04 0F 15 28"));  // bad SUM
  EXPECT_EQ(all(d.feed(rcb4::make_packet(0x0E, {}), 0)), rcb4::make_packet(0x0E, {rcb4::kNak}));
  EXPECT_EQ(all(d.feed(rcb4::encode_single_servo(20, 1, 7500), 0)),
            H("04 0F 15 28"));  // nobody there
  d.inject({SimFaultKind::kDeadServo, -1, 1});
  EXPECT_EQ(all(d.feed(rcb4::encode_single_servo(2, 1, 7500), 0)), H("04 0F 15 28"));
  EXPECT_EQ(all(d.feed(rcb4::encode_read_ram(rcb4::servo_ram_address(2, 4), 2), 0)),
            H("04 00 15 19"));
  EXPECT_EQ(all(d.feed(rcb4::encode_single_servo(4, 1, 7500), 0)), H("04 0F 06 19"));
}

TEST(SimRcb4, SkipsGarbageSizeBytesAndFindsTheNextPacket) {
  SimDevice d(rcb4_config());
  Bytes in = H("FF 00 01");
  const Bytes ack = rcb4::encode_ack_check();
  in.insert(in.end(), ack.begin(), ack.end());
  EXPECT_EQ(all(d.feed(in, 0)), H("04 FE 06 08"));
}

TEST(SimRcb4, FaultsBreakChecksumAndProduceInvalidGarbage) {
  SimDevice d(rcb4_config());
  d.inject({SimFaultKind::kBadChecksum, 1});
  EXPECT_EQ(all(d.feed(rcb4::encode_ack_check(), 0)), H("04 FE 06 09"));
  d.inject({SimFaultKind::kGarbage, -1});
  for (int i = 0; i < 20; ++i) {
    auto r = all(d.feed(rcb4::encode_ack_check(), 0));
    EXPECT_GT(r[0], rcb4::kMaxPacket);
  }
}

TEST(SimFaultNames, ParseAndPrintRoundTrip) {
  for (auto k : {SimFaultKind::kSilence, SimFaultKind::kBadChecksum, SimFaultKind::kGarbage,
                 SimFaultKind::kLate, SimFaultKind::kDeadServo})
    EXPECT_EQ(parse_sim_fault(to_string(k)), k);
  EXPECT_FALSE(parse_sim_fault("gremlins").has_value());
}

}  // namespace
}  // namespace mealassist::servo
