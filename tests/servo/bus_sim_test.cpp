// The real driver (TermiosSerialPort + IcsBus / Rcb4Bus) against the simulated board on a
// pseudo-terminal, end to end: moves, reads, echo, the ID-0 quirk, every injected fault,
// bounded retries, and the safe range (nothing outside it ever reaches the line).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <random>
#include <thread>
#include <type_traits>

#include "mealassist/arm/arm.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/servo/ics.hpp"
#include "mealassist/servo/rcb4.hpp"
#include "mealassist/servo/servo_bus.hpp"
#include "mealassist/servo/sim_board.hpp"
#include "test_util.hpp"

namespace mealassist::servo {
namespace {
using namespace std::chrono_literals;
using test::H;

/// A reply timeout far above the sim's ~1 ms answer, for tests that do not measure timeouts:
/// a loaded CI machine stalling a thread for a few hundred ms cannot change their outcome.
BusConfig roomy(BusConfig c = {}) {
  c.reply_timeout = 1000ms;
  return c;
}
/// A short timeout for tests that wait for one on purpose (silence, dead servo, absent ID).
BusConfig brief(BusConfig c = {}) {
  c.reply_timeout = 100ms;
  return c;
}

/// A simulated board, a real port on its pty, and a bus over it.
struct Rig {
  SimBoard board;
  TermiosSerialPort port;
  std::unique_ptr<ServoBus> bus;
  std::vector<CommandRecord> log;

  Rig(Protocol protocol, SimConfig sim = {}, BusConfig cfg = roomy())
      : board((sim.protocol = protocol, sim)), port(board.port_path(), cfg.baud) {
    cfg.protocol = protocol;
    bus = make_bus(port, cfg);
    bus->set_logger([this](const CommandRecord& r) { log.push_back(r); });
  }
  /// Waits (bounded) until the simulated servo has reached `counts`.
  bool settles_at(int id, int counts) {
    const auto deadline = std::chrono::steady_clock::now() + 5s;
    while (std::chrono::steady_clock::now() < deadline) {
      if (board.position(id) == counts) return true;
      std::this_thread::sleep_for(5ms);
    }
    return false;
  }
};

SimConfig fast_servos() {
  SimConfig s;
  s.max_rate_counts_per_s = 40000;  // keep waits short
  return s;
}

class BothProtocols : public ::testing::TestWithParam<Protocol> {};
INSTANTIATE_TEST_SUITE_P(Servo, BothProtocols, ::testing::Values(Protocol::kIcs, Protocol::kRcb4),
                         [](const auto& param_info) {
                           return std::string(to_string(param_info.param));
                         });

TEST_P(BothProtocols, MoveReachesTargetAndReadReportsIt) {
  Rig rig(GetParam(), fast_servos());
  auto r = rig.bus->move(1, 9000);
  ASSERT_TRUE(r.ok()) << r.detail;
  EXPECT_EQ(r.attempts, 1);
  if (GetParam() == Protocol::kIcs) {
    EXPECT_EQ(r.position_counts, 7500);  // where it was
  }
  ASSERT_TRUE(rig.settles_at(1, 9000));
  auto p = rig.bus->read_position(1);
  ASSERT_TRUE(p.ok()) << p.detail;
  EXPECT_EQ(p.position_counts, 9000);
  EXPECT_EQ(rig.board.target(1), 9000);
}

TEST_P(BothProtocols, MoveManyMovesEveryJointAndHomeIs7500) {
  Rig rig(GetParam(), fast_servos());
  const ServoTarget pose[] = {{1, 8000}, {2, 7000}, {3, 9100}};
  for (const auto& r : rig.bus->move_many(pose)) ASSERT_TRUE(r.ok()) << r.detail;
  EXPECT_TRUE(rig.settles_at(1, 8000));
  EXPECT_TRUE(rig.settles_at(2, 7000));
  EXPECT_TRUE(rig.settles_at(3, 9100));
  if (GetParam() == Protocol::kRcb4) {
    EXPECT_EQ(rig.board.frames().size(), 1u);  // one 0x10 packet
    EXPECT_EQ(rig.board.frames()[0][1], 0x10);
  } else {
    EXPECT_EQ(rig.board.frames().size(), 3u);
  }
  const ServoTarget home[] = {{1, kHomeCounts}, {2, kHomeCounts}, {3, kHomeCounts}};
  for (const auto& r : rig.bus->move_many(home)) ASSERT_TRUE(r.ok()) << r.detail;
  for (int id : {1, 2, 3}) EXPECT_TRUE(rig.settles_at(id, 7500)) << id;
}

TEST_P(BothProtocols, FreeThenHoldKeepsTheServoWhereItIs) {
  Rig rig(GetParam(), fast_servos());
  ASSERT_TRUE(rig.bus->move(2, 8200).ok());
  ASSERT_TRUE(rig.settles_at(2, 8200));
  ASSERT_TRUE(rig.bus->free(2).ok());
  EXPECT_TRUE(rig.board.is_free(2));
  auto h = rig.bus->hold(2);
  ASSERT_TRUE(h.ok()) << h.detail;
  EXPECT_EQ(h.position_counts, 8200);
  EXPECT_FALSE(rig.board.is_free(2));
  EXPECT_EQ(rig.board.target(2), 8200);
}

TEST_P(BothProtocols, PingFindsPresentServosAndNotAbsentOnes) {
  BusConfig cfg;
  cfg.reply_timeout = 300ms;  // the absent servo waits it out 3 times
  Rig rig(GetParam(), {}, cfg);
  auto ok = rig.bus->ping(1);
  EXPECT_TRUE(ok.ok()) << ok.detail;
  auto missing = rig.bus->ping(9);
  EXPECT_FALSE(missing.ok());
  EXPECT_NE(missing.detail.find(rig.board.port_path()), std::string::npos) << missing.detail;
}

TEST_P(BothProtocols, SetSpeedReachesTheServo) {
  Rig rig(GetParam());
  auto r = rig.bus->set_speed(3, 40);
  ASSERT_TRUE(r.ok()) << r.detail;
  EXPECT_EQ(rig.bus->set_speed(3, 0).fault, Fault::kInvalidArgument);
  EXPECT_EQ(rig.bus->set_speed(3, 128).fault, Fault::kInvalidArgument);
}

TEST_P(BothProtocols, OneWriteCallPerFrame) {
  Rig rig(GetParam());
  ASSERT_TRUE(rig.bus->move(1, 7600).ok());
  ASSERT_TRUE(rig.bus->read_position(1).ok());
  EXPECT_EQ(rig.port.write_calls(), rig.board.frames().size());
  EXPECT_EQ(rig.port.write_calls(), rig.log.size());
}

TEST_P(BothProtocols, EveryFrameIsLoggedWithItsReply) {
  Rig rig(GetParam());
  ASSERT_TRUE(rig.bus->move(1, 7700).ok());
  ASSERT_EQ(rig.log.size(), 1u);
  const auto& rec = rig.log[0];
  EXPECT_EQ(rec.op, BusOp::kMove);
  ASSERT_EQ(rec.targets.size(), 1u);
  EXPECT_EQ(rec.targets[0].id, 1);
  EXPECT_EQ(rec.targets[0].counts, 7700);
  EXPECT_EQ(rec.attempt, 1);
  EXPECT_EQ(rec.tx, rig.board.frames()[0]);
  EXPECT_EQ(rec.fault, Fault::kNone);
  EXPECT_FALSE(rec.rx.empty());
  EXPECT_EQ(rec.port, rig.board.port_path());
}

// ---- faults: reported, retried within bounds ----

struct FaultCase {
  SimFaultKind kind;
  Fault ics, rcb4;  // what the driver reports
};
class EveryFault : public ::testing::TestWithParam<std::tuple<Protocol, FaultCase>> {};
INSTANTIATE_TEST_SUITE_P(
    Servo, EveryFault,
    ::testing::Combine(
        ::testing::Values(Protocol::kIcs, Protocol::kRcb4),
        ::testing::Values(
            FaultCase{SimFaultKind::kSilence, Fault::kTimeout, Fault::kTimeout},
            FaultCase{SimFaultKind::kBadChecksum, Fault::kBadData, Fault::kBadChecksum},
            FaultCase{SimFaultKind::kGarbage, Fault::kWrongCommand, Fault::kBadLength},
            FaultCase{SimFaultKind::kLate, Fault::kTimeout, Fault::kTimeout})),
    [](const auto& param_info) {
      return std::string(to_string(std::get<0>(param_info.param))) + "_" +
             std::string(to_string(std::get<1>(param_info.param).kind));
    });

TEST_P(EveryFault, PersistentFaultIsReportedAfterBoundedRetries) {
  const auto [protocol, fc] = GetParam();
  BusConfig cfg = brief();
  cfg.retries = 2;
  Rig rig(protocol, {}, cfg);
  // A late reply lands 1.5 s after its frame, far past the whole 3 x 100 ms retry budget: only
  // a stall of over 1.2 s could let attempt 3 read attempt 1's reply.
  rig.board.inject({fc.kind, -1, -1, 1500ms});
  auto r = rig.bus->move(1, 8000);
  EXPECT_FALSE(r.ok());
  const Fault want = protocol == Protocol::kIcs ? fc.ics : fc.rcb4;
  EXPECT_EQ(r.fault, want) << r.detail;
  EXPECT_EQ(r.attempts, 3);  // 1 + retries, never more
  EXPECT_EQ(r.attempt_faults.size(), 3u);
  EXPECT_EQ(rig.board.frames().size(), 3u);
  EXPECT_NE(r.detail.find(rig.board.port_path()), std::string::npos) << r.detail;
  EXPECT_NE(r.detail.find(std::string(to_string(want))), std::string::npos) << r.detail;
  EXPECT_NE(r.detail.find("3 attempt"), std::string::npos) << r.detail;
}

TEST_P(EveryFault, OneBadReplyIsRetriedAndTheCommandSucceeds) {
  const auto [protocol, fc] = GetParam();
  Rig rig(protocol, {}, brief());
  // Late = 1 s after its frame, 10x the 100 ms timeout: attempt 1 sees it only after a 900 ms
  // stall; it lands long after attempt 2 succeeded.
  const auto injected = std::chrono::steady_clock::now();
  rig.board.inject({fc.kind, 1, -1, 1000ms});
  auto r = rig.bus->move(1, 8000);
  ASSERT_TRUE(r.ok()) << r.detail;
  EXPECT_GE(r.attempts, 2);
  EXPECT_LE(r.attempts, 3);
  EXPECT_EQ(r.attempt_faults.front(), protocol == Protocol::kIcs ? fc.ics : fc.rcb4);
  EXPECT_EQ(r.attempt_faults.back(), Fault::kNone);
  EXPECT_EQ(rig.board.target(1), 8000);
  if (fc.kind == SimFaultKind::kLate)  // let the late reply land; the next call flushes it
    std::this_thread::sleep_until(injected + 1300ms);
  auto again = rig.bus->read_position(1);
  EXPECT_TRUE(again.ok()) << again.detail;
}

TEST(BusFaults, ZeroRetriesMeansExactlyOneAttempt) {
  BusConfig cfg = brief();
  cfg.retries = 0;
  Rig rig(Protocol::kIcs, {}, cfg);
  rig.board.inject({SimFaultKind::kSilence});
  auto r = rig.bus->move(1, 8000);
  EXPECT_EQ(r.fault, Fault::kTimeout);
  EXPECT_EQ(r.attempts, 1);
  EXPECT_EQ(rig.board.frames().size(), 1u);
}

TEST(BusFaults, IcsDeadServoTimesOutWhileTheOthersStillAnswer) {
  BusConfig cfg;
  cfg.reply_timeout = 300ms;  // waited out 3 times for the dead servo
  Rig rig(Protocol::kIcs, {}, cfg);
  rig.board.inject({SimFaultKind::kDeadServo, -1, 2});
  auto dead = rig.bus->move(2, 8000);
  EXPECT_EQ(dead.fault, Fault::kTimeout);
  EXPECT_NE(dead.detail.find("servo 2"), std::string::npos) << dead.detail;
  EXPECT_NE(dead.detail.find("echo only"), std::string::npos) << dead.detail;
  EXPECT_TRUE(rig.bus->move(1, 8000).ok());
  EXPECT_TRUE(rig.bus->move(3, 8000).ok());
}

TEST(BusFaults, Rcb4DeadServoIsNakedWhileTheOthersStillMove) {
  Rig rig(Protocol::kRcb4);
  rig.board.inject({SimFaultKind::kDeadServo, -1, 2});
  auto dead = rig.bus->move(2, 8000);
  EXPECT_EQ(dead.fault, Fault::kNak);
  EXPECT_EQ(dead.attempts, 3);
  EXPECT_TRUE(rig.bus->move(1, 8000).ok());
  const ServoTarget pose[] = {{1, 7600}, {2, 7600}};
  auto many = rig.bus->move_many(pose);
  EXPECT_EQ(many[0].fault, Fault::kNak);
}

TEST(BusFaults, IcsEchoMismatchIsDetected) {
  // A second device answering on top of the frame corrupts the loop-back: model it with a
  // port whose echo differs from what was sent.
  struct CorruptEcho final : SerialPort {
    std::string n = "corrupt";
    void write(const Bytes&) override {}
    Bytes read(std::size_t, std::chrono::microseconds) override { return H("81 3B 4C 01 3A 4C"); }
    void flush_input() override {}
    const std::string& name() const override { return n; }
  } port;
  IcsBus bus(port, BusConfig{});
  auto r = bus.move(1, 7500);
  EXPECT_EQ(r.fault, Fault::kEchoMismatch);
  EXPECT_EQ(r.attempts, 3);
}

TEST(BusFaults, IcsStaleBytesBeforeTheEchoAreSkipped) {
  struct Stale final : SerialPort {
    std::string n = "stale";
    int reads = 0;
    void write(const Bytes&) override {}
    Bytes read(std::size_t, std::chrono::microseconds) override {
      return ++reads == 1 ? H("01 3A 4C 81 3A 4C") : H("01 3A 40");  // late old reply first
    }
    void flush_input() override {}
    const std::string& name() const override { return n; }
  } port;
  IcsBus bus(port, BusConfig{});
  auto r = bus.move(1, 7500);
  ASSERT_TRUE(r.ok()) << r.detail;
  EXPECT_EQ(r.position_counts, (0x3A << 7) | 0x40);
}

// ---- the safe range ----

TEST_P(BothProtocols, OutOfRangeTargetIsRefusedBeforeAnyByteIsSent) {
  BusConfig cfg = roomy();
  cfg.safe = {5000, 10000};
  Rig rig(GetParam(), {}, cfg);
  for (int bad : {4999, 10001, 3500, 11500, 0, -1, 16383, 32767}) {
    auto r = rig.bus->move(1, bad);
    EXPECT_EQ(r.fault, Fault::kOutOfSafeRange) << bad;
    EXPECT_EQ(r.attempts, 0);
    EXPECT_NE(r.detail.find("refused"), std::string::npos);
  }
  const ServoTarget pose[] = {{1, 8000}, {2, 10001}, {3, 8000}};
  for (const auto& r : rig.bus->move_many(pose)) EXPECT_EQ(r.fault, Fault::kOutOfSafeRange);
  std::this_thread::sleep_for(20ms);
  EXPECT_TRUE(rig.board.frames().empty());  // not one byte reached the line
  EXPECT_EQ(rig.port.write_calls(), 0u);
  ASSERT_FALSE(rig.log.empty());
  EXPECT_EQ(rig.log[0].attempt, 0);  // refusals are logged too
  EXPECT_TRUE(rig.log[0].tx.empty());
  EXPECT_TRUE(rig.bus->move(1, 5000).ok());
  EXPECT_TRUE(rig.bus->move(1, 10000).ok());
  EXPECT_THROW(rig.bus->plan(BusOp::kMove, pose), std::invalid_argument);
}

TEST_P(BothProtocols, RandomTargetsNeverPutAnUnsafeValueOnTheLine) {
  BusConfig cfg;
  cfg.safe = {4000, 11000};
  cfg.retries = 1;
  Rig rig(GetParam(), fast_servos(), cfg);
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> any(-2000, 20000), id(1, 3);
  int sent = 0;
  for (int i = 0; i < 60; ++i) {
    if (i % 20 == 10) rig.board.inject({SimFaultKind::kGarbage, 2});
    const int t = any(rng);
    auto r = rig.bus->move(id(rng), t);
    if (!cfg.safe.contains(t)) {
      EXPECT_EQ(r.fault, Fault::kOutOfSafeRange);
    } else {
      sent += r.attempts;
    }
  }
  ASSERT_GT(sent, 0);
  for (const Bytes& f : rig.board.frames()) {
    int value = 0;
    if (GetParam() == Protocol::kIcs) {
      ASSERT_EQ(f[0] & 0xE0, 0x80);
      value = (f[1] << 7) | f[2];
    } else {
      ASSERT_EQ(f[1], 0x0F);
      value = f[4] | (f[5] << 8);
    }
    EXPECT_TRUE(cfg.safe.contains(value)) << to_hex(f);
  }
}

// The arm's count range and the bus's last check are one type with one default.
static_assert(std::is_same_v<servo::SafeRange, arm::CountRange>);
static_assert(servo::SafeRange{}.min_counts == 4000 && servo::SafeRange{}.max_counts == 11000);

TEST_P(BothProtocols, HoldIsRefusedWhenTheServoRestsOutsideTheSafeRange) {
  SimConfig sim;
  sim.start_counts = 4000;  // free, resting below the safe range
  BusConfig cfg = roomy();
  cfg.safe = {5000, 10000};
  Rig rig(GetParam(), sim, cfg);
  if (GetParam() == Protocol::kIcs) {
    ASSERT_TRUE(rig.bus->free(1).ok());
  }
  auto h = rig.bus->hold(1);
  EXPECT_EQ(h.fault, Fault::kOutOfSafeRange) << h.detail;
  EXPECT_TRUE(rig.board.is_free(1));  // left as it was
}

// ---- ICS specifics ----

TEST(IcsBusQuirk, Id0At115200WithMsbSetIsAcceptedEndToEnd) {
  for (int baud : {115200, 625000, 1250000}) {
    SimConfig sim;
    sim.ids = {0};
    sim.baud = baud;
    BusConfig cfg = roomy();
    cfg.baud = baud;
    cfg.ids = {0};
    Rig rig(Protocol::kIcs, sim, cfg);
    auto r = rig.bus->move(0, 7500);
    ASSERT_TRUE(r.ok()) << baud << ": " << r.detail;
    ASSERT_EQ(rig.log.size(), 1u);
    EXPECT_EQ(rig.log[0].rx, baud == 115200 ? H("80 3A 4C 80 3A 4C") : H("80 3A 4C 00 3A 4C"));
  }
}

TEST(IcsBusQuirk, ASimAtTheWrongRateForTheQuirkIsCaught) {
  SimConfig sim;
  sim.ids = {0};
  sim.baud = 115200;  // answers 80
  BusConfig cfg = roomy();
  cfg.baud = 625000;  // expects 00
  cfg.ids = {0};
  cfg.retries = 0;
  Rig rig(Protocol::kIcs, sim, cfg);
  EXPECT_EQ(rig.bus->move(0, 7500).fault, Fault::kWrongCommand);
}

TEST(IcsBusEcho, LogShowsEchoThenReplyAndTheResultHoldsOnlyTheReply) {
  Rig rig(Protocol::kIcs);
  auto r = rig.bus->move(1, 7500);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(rig.log[0].rx, H("81 3A 4C 01 3A 4C"));
  EXPECT_EQ(r.position_counts, 7500);
}

TEST(IcsBusRead, Ics35ServoWithoutHistoryReportsUnsupportedAndStaysFree) {
  SimConfig sim;
  sim.ics36_position_read = false;
  BusConfig cfg = brief();  // the ICS 3.6 probe is waited out once
  cfg.retries = 0;
  Rig rig(Protocol::kIcs, sim, cfg);
  auto r = rig.bus->read_position(1);
  EXPECT_EQ(r.fault, Fault::kUnsupported);
  EXPECT_NE(r.detail.find("ICS 3.6"), std::string::npos) << r.detail;
  EXPECT_TRUE(rig.board.is_free(1));
  // After a free (which reports the position), read works by re-sending the free.
  auto f = rig.bus->free(1);
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f.position_counts, 7500);
  auto again = rig.bus->read_position(1);
  ASSERT_TRUE(again.ok()) << again.detail;
  EXPECT_EQ(again.position_counts, 7500);
  EXPECT_TRUE(rig.board.is_free(1));
  EXPECT_EQ(rig.log.back().tx, H("81 00 00"));
}

/// Reads servo `id` until it reports a position strictly between `from` and `to` (mid-way),
/// or `limit` passes; the last result is returned.
BusResult read_until_midway(ServoBus& bus, int id, int from, int to,
                            std::chrono::milliseconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  BusResult r;
  do {
    r = bus.read_position(id);
    if (!r.ok() || (*r.position_counts > from && *r.position_counts < to)) return r;
    std::this_thread::sleep_for(5ms);
  } while (std::chrono::steady_clock::now() < deadline);
  return r;
}

TEST(IcsBusRead, ReadOfAMovingServoIsReadOnlyAndLeavesItsTarget) {
  SimConfig sim;
  sim.max_rate_counts_per_s = 200;  // 5 s for the move: polling finds it mid-way, even under load
  Rig rig(Protocol::kIcs, sim);
  ASSERT_TRUE(rig.bus->move(1, 8500).ok());
  auto r = read_until_midway(*rig.bus, 1, 7500, 8500, 4000ms);
  ASSERT_TRUE(r.ok()) << r.detail;
  EXPECT_GT(*r.position_counts, 7500);
  EXPECT_LT(*r.position_counts, 8500);
  EXPECT_EQ(rig.board.target(1), 8500);
  const auto frames = rig.board.frames();
  ASSERT_GE(frames.size(), 2u);
  for (std::size_t i = 1; i < frames.size(); ++i)  // every read is the ICS 3.6 read, never a move
    EXPECT_EQ(frames[i], ics::encode_read(1, ics::Sub::kPosition)) << to_hex(frames[i]);
}

TEST(IcsBusRead, ReadAfterAnotherClientFreedTheServoDoesNotReEnergiseIt) {
  // Another process (modelled by a second bus on the same line) frees the servo this bus moved.
  for (bool ics36 : {true, false}) {
    SimConfig sim = fast_servos();
    sim.ics36_position_read = ics36;
    BusConfig cfg = roomy();
    if (!ics36) cfg.reply_timeout = 100ms;  // the ICS 3.6 probe is waited out
    Rig rig(Protocol::kIcs, sim, cfg);
    ASSERT_TRUE(rig.bus->move(1, 8500).ok());
    ASSERT_TRUE(rig.settles_at(1, 8500));
    IcsBus other(rig.port, roomy());
    ASSERT_TRUE(other.free(1).ok());
    ASSERT_TRUE(rig.board.is_free(1));
    const std::size_t before = rig.board.frames().size();
    auto r = rig.bus->read_position(1);
    EXPECT_TRUE(rig.board.is_free(1)) << "ics36=" << ics36;
    for (std::size_t i = before; i < rig.board.frames().size(); ++i)
      EXPECT_EQ(rig.board.frames()[i], ics::encode_read(1, ics::Sub::kPosition))
          << to_hex(rig.board.frames()[i]);
    if (ics36) {
      ASSERT_TRUE(r.ok()) << r.detail;
      EXPECT_EQ(r.position_counts, 8500);
    } else {
      EXPECT_EQ(r.fault, Fault::kUnsupported);
      EXPECT_NE(r.detail.find("Nothing was sent that could move it"), std::string::npos)
          << r.detail;
      // Known ICS 3.5 now: the next read sends nothing at all.
      const std::size_t n = rig.board.frames().size();
      EXPECT_EQ(rig.bus->read_position(1).fault, Fault::kUnsupported);
      EXPECT_EQ(rig.board.frames().size(), n);
      // Only the explicitly named call re-sends the move, and it does re-energise the servo.
      auto& ics_bus = dynamic_cast<IcsBus&>(*rig.bus);
      auto m = ics_bus.read_position_resending_move(1);
      ASSERT_TRUE(m.ok()) << m.detail;
      EXPECT_EQ(rig.log.back().tx, ics::encode_position(1, 8500));
      EXPECT_FALSE(rig.board.is_free(1));
    }
  }
}

TEST(IcsBusRead, HoldOfAnIcs35ServoCapturesWithFreeAndNeverResendsTheOldTarget) {
  SimConfig sim;
  sim.ics36_position_read = false;
  sim.max_rate_counts_per_s = 200;  // still moving when hold comes
  BusConfig cfg = brief();
  Rig rig(Protocol::kIcs, sim, cfg);
  ASSERT_TRUE(rig.bus->move(1, 8500).ok());
  std::this_thread::sleep_for(20ms);  // any time before the 5 s move ends
  auto h = rig.bus->hold(1);
  ASSERT_TRUE(h.ok()) << h.detail;
  ASSERT_TRUE(h.position_counts.has_value());
  EXPECT_LT(*h.position_counts, 8500);
  EXPECT_EQ(rig.board.target(1), *h.position_counts);
  EXPECT_FALSE(rig.board.is_free(1));
  const auto frames = rig.board.frames();
  ASSERT_GE(frames.size(), 3u);
  EXPECT_EQ(frames[frames.size() - 2], ics::encode_free(1));
  EXPECT_EQ(frames.back(), ics::encode_position(1, *h.position_counts));
  for (std::size_t i = 1; i < frames.size(); ++i)
    EXPECT_NE(frames[i], ics::encode_position(1, 8500));
}

TEST(IcsBusId, ReadsAndWritesTheIdOfASingleServo) {
  SimConfig sim;
  sim.ids = {0};
  BusConfig cfg = roomy();
  cfg.ids = {0};
  Rig rig(Protocol::kIcs, sim, cfg);
  auto& bus = dynamic_cast<IcsBus&>(*rig.bus);
  auto id = bus.read_id();
  ASSERT_TRUE(id.ok()) << id.detail;
  EXPECT_EQ(id.value, 0);
  EXPECT_FALSE(id.position_counts.has_value());
  ASSERT_TRUE(bus.write_id(2).ok());
  EXPECT_EQ(bus.read_id().value, 2);
  EXPECT_TRUE(bus.move(2, 7500).ok());
}

TEST(IcsBusParameters, ReadsStretchTemperatureAndTheEepromImage) {
  Rig rig(Protocol::kIcs);
  auto& bus = dynamic_cast<IcsBus&>(*rig.bus);
  auto ping = bus.ping(1);
  ASSERT_TRUE(ping.ok()) << ping.detail;
  EXPECT_EQ(ping.value, 30);  // stretch, as in the manual's example
  EXPECT_FALSE(ping.position_counts.has_value());
  auto t = bus.read_parameter(1, static_cast<std::uint8_t>(ics::Sub::kTemperature));
  ASSERT_TRUE(t.ok()) << t.detail;
  EXPECT_TRUE(t.value.has_value());
  ASSERT_TRUE(bus.set_speed(1, 90).ok());
  EXPECT_EQ(bus.read_parameter(1, static_cast<std::uint8_t>(ics::Sub::kSpeed)).value, 90);
  EXPECT_EQ(bus.read_parameter(1, 5).fault, Fault::kInvalidArgument);
  auto e = bus.read_eeprom(2);
  ASSERT_TRUE(e.ok()) << e.detail;
  auto parsed = ics::parse_eeprom(*e.value);
  ASSERT_TRUE(parsed.ok());
  EXPECT_EQ(parsed.value->id, 2);
  EXPECT_EQ(parsed.value->min_pulse_counts, 3500);
  EXPECT_EQ(rig.log.back().rx.size(), 68u);  // 2 echo + 66 reply
}

TEST(Rcb4BusVersion, ReadsTheBoardsVersionString) {
  Rig rig(Protocol::kRcb4);
  auto v = dynamic_cast<Rcb4Bus&>(*rig.bus).version();
  ASSERT_TRUE(v.ok()) << v.detail;
  EXPECT_NE(v.value->find("RCB-4"), std::string::npos);
}

TEST(Rcb4BusSio, ServosOnSio5To8UseOddIcsNumbers) {
  SimConfig sim;
  sim.rcb4_sio = 2;
  BusConfig cfg = roomy();
  cfg.rcb4_sio = 2;
  Rig rig(Protocol::kRcb4, sim, cfg);
  ASSERT_TRUE(rig.bus->move(1, 7600).ok());
  EXPECT_EQ(rig.board.frames()[0][2], 3);  // icsNo = 1*2 + 1
}

// ---- configuration and the port ----

TEST(BusConfig, RejectsUnsafeOrMalformedSettings) {
  auto bad = [](auto edit) {
    BusConfig c;
    edit(c);
    EXPECT_THROW(c.validate(), ConfigError);
  };
  bad([](BusConfig& c) { c.safe = {3000, 9000}; });
  bad([](BusConfig& c) { c.safe = {5000, 12000}; });
  bad([](BusConfig& c) { c.safe = {9000, 8000}; });
  bad([](BusConfig& c) { c.baud = 9600; });
  bad([](BusConfig& c) { c.retries = -1; });
  bad([](BusConfig& c) { c.retries = 11; });
  bad([](BusConfig& c) { c.reply_timeout = 0ms; });
  bad([](BusConfig& c) { c.ids = {1, 1}; });
  bad([](BusConfig& c) { c.ids = {32}; });
  bad([](BusConfig& c) {
    c.protocol = Protocol::kRcb4;
    c.ids = {18};
  });
  bad([](BusConfig& c) { c.rcb4_speed_frames = 0; });
  EXPECT_NO_THROW(BusConfig{}.validate());
}

TEST(BusConfig, Rcb4TakesTheThreeRatesOfItsComPortAndNoOther) {
  BusConfig c;
  c.protocol = Protocol::kRcb4;
  for (int baud : {115200, 625000, 1250000}) {
    c.baud = baud;
    EXPECT_NO_THROW(c.validate()) << baud;
  }
  const auto rates = supported_bauds(Protocol::kRcb4);
  EXPECT_EQ(std::vector<int>(rates.begin(), rates.end()),
            (std::vector<int>{115200, 625000, 1250000}));
  for (int baud : {0, -115200, 9600, 57600, 115201, 250000, 1000000, 1500000, 3000000}) {
    c.baud = baud;
    try {
      c.validate();
      ADD_FAILURE() << baud << " accepted for RCB-4";
    } catch (const ConfigError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("servo baud rate " + std::to_string(baud)), std::string::npos) << what;
      EXPECT_NE(what.find("RCB-4HV's COM port"), std::string::npos) << what;
      EXPECT_NE(what.find("(115200, 625000 or 1250000)"), std::string::npos) << what;
    }
  }
}

TEST(BusConfig, EachProtocolChecksItsOwnRatesAndIds) {
  for (Protocol p : {Protocol::kIcs, Protocol::kRcb4}) {
    EXPECT_TRUE(is_supported_baud(p, 625000)) << to_string(p);
    EXPECT_FALSE(is_supported_baud(p, 38400)) << to_string(p);
  }
  BusConfig ics;
  ics.baud = 9600;
  try {
    ics.validate();
    ADD_FAILURE() << "9600 accepted for ICS";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("ICS 3.5 servos"), std::string::npos) << e.what();
  }
  EXPECT_EQ(max_servo_id(Protocol::kIcs), 31);
  EXPECT_EQ(max_servo_id(Protocol::kRcb4), 17);
}

TEST(MakeBus, GivesTheBusOfTheConfiguredProtocol) {
  for (Protocol p : {Protocol::kIcs, Protocol::kRcb4}) {
    SimConfig sim;
    sim.protocol = p;
    SimBoard board(sim);
    TermiosSerialPort port(board.port_path(), 115200);
    BusConfig cfg;
    cfg.protocol = p;
    auto bus = make_bus(port, cfg);
    ASSERT_NE(bus, nullptr);
    EXPECT_EQ(bus->config().protocol, p);
    if (p == Protocol::kIcs) {
      EXPECT_NE(dynamic_cast<IcsBus*>(bus.get()), nullptr);
    } else {
      EXPECT_NE(dynamic_cast<Rcb4Bus*>(bus.get()), nullptr);
    }
  }
}

TEST(Rcb4Bus, ValidatesItsSettingsAsRcb4WhateverTheConfigSaid) {
  SimConfig sim;
  sim.protocol = Protocol::kRcb4;
  SimBoard board(sim);
  TermiosSerialPort port(board.port_path(), 115200);
  BusConfig cfg;  // protocol kIcs, where ID 20 is fine; the RCB-4 addresses 0..17 only
  cfg.ids = {1, 20};
  EXPECT_THROW({ Rcb4Bus refused(port, cfg); }, ConfigError);
  cfg.ids = {1, 17};
  Rcb4Bus bus(port, cfg);
  EXPECT_EQ(bus.config().protocol, Protocol::kRcb4);
}

TEST(SerialPortErrors, MissingDeviceNamesItAndSaysWhatToCheck) {
  try {
    TermiosSerialPort p("/dev/ttyUSB-mealassist-missing", 115200);
    FAIL() << "opened a missing device";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/ttyUSB-mealassist-missing"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos);
  }
}

TEST(SerialPortErrors, NotATtyIsRefused) {
  try {
    TermiosSerialPort p("/dev/null", 115200);
    FAIL() << "opened /dev/null as a serial port";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("not a tty"), std::string::npos) << e.what();
  }
}

TEST(SerialPortErrors, PermissionDeniedMentionsTheDialoutGroup) {
  if (::geteuid() == 0) GTEST_SKIP() << "running as root: permissions are not enforced";
  SimBoard board({});
  ASSERT_EQ(::chmod(board.port_path().c_str(), 0), 0);
  try {
    TermiosSerialPort p(board.port_path(), 115200);
    FAIL() << "opened a device without permission";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("dialout"), std::string::npos) << e.what();
  }
}

TEST(SerialPortErrors, ASecondOpenOfTheSamePortIsRefusedAsBusy) {
  SimBoard board({});
  TermiosSerialPort first(board.port_path(), 115200);
  try {
    TermiosSerialPort second(board.port_path(), 115200);
    FAIL() << "opened the port twice";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("in use"), std::string::npos) << e.what();
  }
}

TEST(SerialPort, OpensAtEveryIcsRateAndReadTimesOutWithWhatCame) {
  for (int baud : {115200, 625000, 1250000}) {
    SimBoard board({});
    TermiosSerialPort p(board.port_path(), baud);
    EXPECT_EQ(p.baud(), baud);
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_TRUE(p.read(3, 20ms).empty());
    EXPECT_GE(std::chrono::steady_clock::now() - t0, 19ms);
    p.write(H("81 3A 4C"));
    EXPECT_EQ(p.read(6, 500ms), H("81 3A 4C 01 3A 4C"));
  }
}

TEST(SerialPort, FlushDiscardsUnreadBytes) {
  SimBoard board({});
  TermiosSerialPort p(board.port_path(), 115200);
  p.write(H("81 3A 4C"));
  ASSERT_EQ(p.read(3, 1000ms), H("81 3A 4C"));  // the echo came, the reply is behind it
  std::this_thread::sleep_for(50ms);
  p.flush_input();
  EXPECT_TRUE(p.read(1, 20ms).empty());
}

}  // namespace
}  // namespace mealassist::servo
