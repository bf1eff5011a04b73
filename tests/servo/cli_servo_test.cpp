// `mealassist servo` end to end: --dry-run bytes, --port sim through the real driver, faults
// and a missing port give a clear message and a non-zero exit.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "common/run_cli.hpp"

namespace {

using mealassist::test::CliResult;

// One process per call (the binary links OpenCV and dlib, so starting it is not free).
// Fields used: exit_code, out (stdout), all (stdout and stderr).
CliResult run(const std::string& args) { return mealassist::test::run_cli("servo " + args); }

bool has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(ServoCli, DryRunPrintsTheIcsFramesOnePerLine) {
  auto r = run("--protocol ics --dry-run home");
  EXPECT_EQ(r.exit_code, 0) << r.all;
  EXPECT_EQ(r.out, "81 3A 4C\n82 3A 4C\n83 3A 4C\n");
  // The ends of the ICS travel (KONDO.md examples 7, 8) need the safe range widened explicitly.
  EXPECT_EQ(run("--dry-run --safe-min 3500 --id 5 move --pos 3500").out, "85 1B 2C\n");
  EXPECT_EQ(run("--dry-run --safe-max 11500 --id 5 move --pos 11500").out, "85 59 6C\n");
  EXPECT_EQ(run("--dry-run --id 3 free").out, "83 00 00\n");
  EXPECT_EQ(run("--dry-run --id 1 ping").out, "A1 01\n");
  EXPECT_EQ(run("--dry-run --id 1 read").out, "A1 05\n");
  EXPECT_EQ(run("--dry-run --id 10 --speed 100 move --pos 7500").out, "CA 02 64\n8A 3A 4C\n");
}

TEST(ServoCli, DryRunPrintsTheRcb4Packets) {
  // Servos 1,2,3 on SIO1-4 are icsNo 2,4,6; home is one 0x10 packet, default 2 frames.
  EXPECT_EQ(run("--protocol rcb4 --dry-run home").out,
            "0F 10 54 00 00 00 00 02 4C 1D 4C 1D 4C 1D B0\n");
  // ID 0 on SIO1-4, 30 frames: KONDO.md R8.
  EXPECT_EQ(run("--protocol rcb4 --dry-run --id 0 --frames 30 move --pos 7500").out,
            "07 0F 00 1E 4C 1D 9D\n");
  EXPECT_EQ(run("--protocol rcb4 --dry-run --id 0 free").out, "07 0F 00 01 00 80 97\n");  // R10
  EXPECT_EQ(run("--protocol rcb4 --dry-run --id 0 read").out,
            "0A 00 20 00 00 00 94 00 02 C0\n");  // R19
  EXPECT_EQ(run("--protocol rcb4 --dry-run --id 16 read").out,
            "0A 00 20 00 00 00 14 03 02 43\n");  // R20
  EXPECT_EQ(run("--protocol rcb4 --dry-run --id 0 ping").out,
            "04 FE 06 08\n0A 00 20 00 00 00 94 00 02 C0\n");
}

TEST(ServoCli, DryRunOpensNoPortEvenAMissingOne) {
  auto r = run("--port /dev/ttyUSB-mealassist-missing --dry-run --id 1 move --pos 7500");
  EXPECT_EQ(r.exit_code, 0) << r.all;
  EXPECT_EQ(r.out, "81 3A 4C\n");
}

TEST(ServoCli, UnsafeTargetIsRefusedBeforeAnythingIsOpenedOrSent) {
  // Default safe range = the arm's, 4000..11000: 3600 and 11400 lie inside the ICS travel
  // (3500..11500) but outside what the arm allows.
  for (const char* args : {"--dry-run --id 1 move --pos 12000", "--dry-run --id 1 move --pos 3499",
                           "--dry-run --id 1 move --pos 3600", "--dry-run --id 3 move --pos 11400",
                           "--port /dev/ttyUSB-mealassist-missing --id 1 move --pos 2000",
                           "--dry-run --safe-min 6000 --id 1 move --pos 5999",
                           "--port sim --id 2 move --pos 0", "--port sim --id 2 move --pos 3999"}) {
    auto r = run(args);
    EXPECT_EQ(r.exit_code, 1) << args;
    EXPECT_TRUE(r.out.empty()) << args << ": " << r.out;  // no frame printed
    EXPECT_TRUE(has(r.all, "outside the safe range")) << args << ": " << r.all;
    EXPECT_FALSE(has(r.all, "simulated")) << args;  // refused before the simulator started
  }
}

TEST(ServoCli, MoveSendsOneCountToOneExplicitServoOnly) {
  // One count is one joint's position: never broadcast to shoulder, elbow and wrist.
  for (const char* args : {"--dry-run move --pos 7500", "--dry-run --ids 1,2,3 move --pos 7500",
                           "--port sim move --pos 3600", "--port sim --ids 2 move --pos 8000"}) {
    auto r = run(args);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.all;
    EXPECT_TRUE(r.out.empty()) << args << ": " << r.out;
    EXPECT_TRUE(has(r.all, "give --id N")) << args << ": " << r.all;
    EXPECT_FALSE(has(r.all, "simulated")) << args;
  }
  EXPECT_EQ(run("--dry-run --id 2 move --pos 8000").out, "82 3E 40\n");
}

TEST(ServoCli, MissingPortIsAClearMessageAndExitOne) {
  auto r = run("--port /dev/ttyUSB-mealassist-missing --protocol ics ping");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(has(r.all, "/dev/ttyUSB-mealassist-missing")) << r.all;
  EXPECT_TRUE(has(r.all, "does not exist")) << r.all;
  auto t = run("--port /dev/null ping");
  EXPECT_EQ(t.exit_code, 1);
  EXPECT_TRUE(has(t.all, "not a tty")) << t.all;
}

TEST(ServoCli, SimPortPingsMovesAndReadsThroughTheRealDriver) {
  for (const char* protocol : {"ics", "rcb4"}) {
    auto p = run(std::string("--port sim --protocol ") + protocol + " ping");
    EXPECT_EQ(p.exit_code, 0) << p.all;
    EXPECT_TRUE(has(p.out, "servo 1: answers")) << p.out;
    EXPECT_TRUE(has(p.out, "servo 3: answers")) << p.out;
    EXPECT_TRUE(has(p.all, "/dev/pts/")) << p.all;
    auto m =
        run(std::string("--port sim --protocol ") + protocol + " --id 2 move --pos 9000 --wait");
    EXPECT_EQ(m.exit_code, 0) << m.all;
    EXPECT_TRUE(has(m.out, "servo 2: moving to 9000 counts")) << m.out;
    // Arrived within the 10-count arrival tolerance (8990..9010: "at 8995" is as good as "at
    // 9003").
    const auto at = m.out.find("servo 2: at ");
    ASSERT_NE(at, std::string::npos) << m.out;
    const int arrived = std::stoi(m.out.substr(at + 12));
    EXPECT_LE(std::abs(arrived - 9000), 10) << m.out;
    EXPECT_TRUE(has(m.out, "counts after")) << m.out;
    auto rd = run(std::string("--port sim --protocol ") + protocol + " read");
    EXPECT_EQ(rd.exit_code, 0) << rd.all;
    EXPECT_TRUE(has(rd.out, "servo 1: 7500 counts")) << rd.out;
  }
}

TEST(ServoCli, VerboseLogsEveryFrameWithItsReply) {
  auto r = run("--port sim --protocol ics --id 1 --verbose move --pos 7500");
  EXPECT_EQ(r.exit_code, 0) << r.all;
  EXPECT_TRUE(has(r.all, "move 1=7500 #1 tx [81 3A 4C] rx [81 3A 4C 01 3A 4C] ok in ")) << r.all;
}

TEST(ServoCli, NoReplyIsAClearMessageAndExitOne) {
  auto r =
      run("--port sim --protocol ics --sim-fault silence --timeout-ms 20 --retries 1 --id 1 ping");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(has(r.all, "no reply")) << r.all;
  EXPECT_TRUE(has(r.all, "2 attempt")) << r.all;
  auto b = run("--port sim --protocol rcb4 --sim-fault silence --timeout-ms 20 --id 1 read");
  EXPECT_EQ(b.exit_code, 1);
  EXPECT_TRUE(has(b.all, "did not answer")) << b.all;
  auto d = run("--port sim --protocol rcb4 --sim-fault dead@2 --timeout-ms 20 --ids 1,2 read");
  EXPECT_EQ(d.exit_code, 1);
  EXPECT_TRUE(has(d.out, "servo 1: 7500 counts")) << d.out;
  EXPECT_TRUE(has(d.all, "NAK")) << d.all;
}

TEST(ServoCli, IdCommandsMatchManualExamples4And5AndWorkOnASingleSimServo) {
  EXPECT_EQ(run("--dry-run id").out, "FF 00 00 00\n");
  EXPECT_EQ(run("--dry-run set-id --to 20").out, "F4 01 01 01\n");
  auto r = run("--port sim id");
  EXPECT_EQ(r.exit_code, 0) << r.all;
  EXPECT_EQ(r.out, "servo ID 0\n");
  auto w = run("--port sim set-id --to 2");
  EXPECT_EQ(w.exit_code, 0) << w.all;
  EXPECT_EQ(w.out, "servo ID 2 set\n");
  EXPECT_EQ(run("--protocol rcb4 --port sim id").exit_code, 2);
  EXPECT_EQ(run("--port sim --id 1 id").exit_code, 2);
  EXPECT_EQ(run("--port sim set-id").exit_code, 2);
  EXPECT_EQ(run("--port sim set-id --to 32").exit_code, 2);
}

TEST(ServoCli, IdCommandFailuresSayWhichServoTheyMean) {
  for (const char* action : {"id", "set-id --to 3"}) {
    auto r =
        run(std::string("--port sim --sim-fault silence --timeout-ms 20 --retries 0 ") + action);
    EXPECT_EQ(r.exit_code, 1) << r.all;
    EXPECT_FALSE(has(r.all, "servo  on")) << action << ": " << r.all;  // no empty servo ID
    EXPECT_TRUE(has(r.all, "the ICS servo (the only one on the bus")) << action << ": " << r.all;
  }
  EXPECT_TRUE(
      has(run("--port sim --sim-fault silence --timeout-ms 20 --retries 0 set-id --to 3").all,
          "being given ID 3"));
}

TEST(ServoCli, SimFaultIsCheckedBeforeAnythingRunsEvenWithDryRun) {
  struct Case {
    const char* args;
    const char* says;
  } cases[] = {
      {"--port /dev/ttyUSB0 --sim-fault bogus --dry-run ping", "only goes with --port sim"},
      {"--sim-fault bogus --dry-run ping", "only goes with --port sim"},
      {"--port sim --sim-fault silence --dry-run ping", "does nothing with --dry-run"},
      {"--port sim --sim-fault dead@99 ping", "the servo ID must be 0..31"},
      {"--port sim --sim-fault late@-1 ping", "the servo ID must be 0..31"},
      {"--port sim --sim-fault dead@x ping", "needs a whole number"},
  };
  for (const auto& c : cases) {
    auto r = run(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << ": " << r.all;
    EXPECT_TRUE(has(r.all, c.says)) << c.args << ": " << r.all;
    EXPECT_TRUE(r.out.empty()) << c.args << ": " << r.out;  // nothing planned or sent
  }
}

TEST(ServoCli, BadUsageExitsTwoWithTheReason) {
  struct Case {
    const char* args;
    const char* says;
  } cases[] = {
      {"--port sim --id 1 move", "move needs --pos"},
      {"--dry-run --ids 1,2, ping", "no empty item"},
      {"--dry-run --ids ,1 ping", "no empty item"},
      {"--dry-run --ids 1,,2 ping", "no empty item"},
      {"--dry-run --ids 1,x ping", "needs a whole number"},
      {"--dry-run --ids 2,2 ping", "twice"},
      {"--port sim", "exactly one action"},
      {"--port sim dance", "unknown action"},
      {"--port sim --protocol can ping", "--protocol must be ics or rcb4"},
      {"--port sim --baud 9600 ping", "--baud must be"},
      {"--port sim --protocol rcb4 --baud 57600 ping",
       "--baud must be 115200, 625000 or 1250000 for --protocol rcb4, got 57600"},
      {"--port sim --id 40 ping", "outside 0..31"},
      {"--port sim --protocol rcb4 --id 18 ping", "outside 0..17"},
      {"--port sim --sim-fault gremlins ping", "--sim-fault must be"},
      {"--port sim --sim-fault dead ping", "dead@2"},
      {"--port /dev/ttyUSB0 --sim-fault silence ping", "only goes with --port sim"},
      {"ping", "--port"},
      {"--port sim read --pos 8000", "--pos only goes with move"},
      {"--port sim --safe-min 3000 ping", "inside 3500..11500"},
  };
  for (const auto& c : cases) {
    auto r = run(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << ": " << r.all;
    EXPECT_TRUE(has(r.all, c.says)) << c.args << ": " << r.all;
  }
  auto h = run("--help");
  EXPECT_EQ(h.exit_code, 0);
  EXPECT_TRUE(has(h.out, "--dry-run"));
}

}  // namespace
