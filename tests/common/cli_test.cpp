// The mealassist binary's top level: help, unknown commands, exit codes; and the shared CLI
// runner (common/run_cli.hpp) itself.
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <string>

#include "common/run_cli.hpp"

using mealassist::test::run_cli;

TEST(Cli, HelpListsEveryCommandAndExitsZero) {
  const auto r = run_cli("help");
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_EQ(r.exit_code, 0);
  for (const char* c : {"detect", "evaluate", "calibrate", "measure", "servo"})
    EXPECT_NE(r.all.find(c), std::string::npos) << c;
}

TEST(Cli, UnknownCommandIsUsageErrorWithExitTwo) {
  const auto r = run_cli("frobnicate");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown command 'frobnicate'"), std::string::npos) << r.describe();
}

TEST(Cli, NoArgumentsPrintsUsageAndExitsTwo) {
  const auto r = run_cli("");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.all.find("usage: mealassist"), std::string::npos) << r.describe();
}

// The runner: these go through the same /bin/sh -c path as the binary.
TEST(RunCli, SeparatesStdoutFromStderrAndKeepsBothInOrderInAll) {
  const auto r = run_cli("help >/dev/null; echo to-out; echo to-err >&2; exit 3");
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_EQ(r.out, "to-out\n");
  EXPECT_EQ(r.err, "to-err\n");
  EXPECT_EQ(r.all, "to-out\nto-err\n");
}

TEST(RunCli, ReportsASignalInsteadOfAnExitCode) {
  const auto r = run_cli("help >/dev/null; kill -TERM $$");
  EXPECT_FALSE(r.exited());
  EXPECT_EQ(r.signal, SIGTERM) << r.describe();
  EXPECT_EQ(r.exit_code, -1);
  EXPECT_NE(r.describe().find("signal"), std::string::npos);
}

TEST(RunCli, KillsACommandThatOutlivesTheTimeout) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = run_cli("help >/dev/null; sleep 30", std::chrono::milliseconds(300));
  EXPECT_TRUE(r.timed_out);
  EXPECT_FALSE(r.exited());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(10));
}

TEST(RunCli, StdinIsEmptySoACommandReadingItDoesNotHang) {
  const auto r = run_cli("help >/dev/null; cat; echo done", std::chrono::seconds(20));
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_EQ(r.out, "done\n");
}
