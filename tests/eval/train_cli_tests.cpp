// `mealassist train` end to end: help, usage errors, a missing folder. (The training itself is
// tested in train_tests.cpp, without the CLI.)
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "common/run_cli.hpp"

namespace {

namespace fs = std::filesystem;
using mealassist::test::CliResult;

CliResult train(const std::string& args) { return mealassist::test::run_cli("train " + args); }

bool contains(const std::string& s, const std::string& what) {
  return s.find(what) != std::string::npos;
}

const std::string kOut =
    (fs::temp_directory_path() / ("mealassist_train_cli_" + std::to_string(::getpid()) + ".bin"))
        .string();

TEST(TrainCli, HelpExitsZeroAndListsTheOptions) {
  for (const char* h : {"--help", "-h"}) {
    const CliResult r = train(h);
    ASSERT_TRUE(r.exited()) << r.describe();
    EXPECT_EQ(r.exit_code, 0) << r.describe();
    for (const char* opt :
         {"--dataset", "--negatives", "--out", "--limit", "--stages", "--skip-fold", "--synthetic",
          "--augment", "--local-stages", "--scan-gates", "--gate-keep", "--opening-patch",
          "--opening-scale", "--opening-ridge"})
      EXPECT_TRUE(contains(r.out, opt)) << opt << "\n" << r.out;
  }
}

TEST(TrainCli, UsageErrorsExitTwoWithAMessage) {
  struct Case {
    std::string args, message;
  };
  const Case cases[] = {
      {"--negatives /tmp --out " + kOut, "--dataset"},                          // no --dataset
      {"--dataset /tmp --negatives /tmp", "--out"},                             // no --out
      {"--dataset /tmp --out " + kOut, "--negatives"},                          // no --negatives
      {"--dataset /tmp --negatives /tmp --out " + kOut + " --bogus", "bogus"},  // unknown flag
      {"--dataset /tmp --negatives /tmp --out " + kOut + " --limit -3", "--limit"},
      {"--dataset /tmp --negatives /tmp --out " + kOut + " extra", "extra"},
      {"--dataset /tmp --negatives /tmp --out " + kOut + " --skip-fold x", "--skip-fold"},
      {"--dataset /tmp --negatives /tmp --out " + kOut + " --skip-fold 2/2", "--skip-fold"},
      {"--dataset /tmp --negatives /tmp --out " + kOut + " --augment 17", "--augment"},
      {"--dataset /tmp --negatives /tmp --out " + kOut + " --synthetic -1", "--synthetic"},
      {"--dataset /tmp --negatives /tmp --out " + kOut + " --scan-gates 9", "--scan-gates"},
      {"--dataset /tmp --negatives /tmp --out " + kOut + " --scan-gates -1", "--scan-gates"},
      {"--dataset /tmp --negatives /tmp --out " + kOut + " --gate-keep 0", "--gate-keep"},
      {"--dataset /tmp --negatives /tmp --out " + kOut + " --gate-keep 1.01", "--gate-keep"},
      {"--dataset /tmp --negatives /tmp --out " + kOut + " --spoon 1.5", "--spoon"},
      {"--dataset /tmp --negatives /tmp --out " + kOut + " --spoon -0.1", "--spoon"},
      {"--dataset /tmp --negatives /tmp --out " + kOut + " --refit-face 1", "--refit-face"},
      {"--dataset /tmp --negatives /tmp --out " + kOut + " --refit-lips 0", "--refit-lips"},
      {"--dataset /tmp --negatives /tmp --out " + kOut + " --refit-lips 2", "--refit-lips"},
      {"--dataset /tmp --negatives /tmp --out " + kOut + " --opening-tree-depth 9",
       "--opening-tree-depth"},
      {"--dataset /tmp --out " + kOut + " --refit-open /etc/hostname --refit-face 1",
       "--negatives"},
  };
  for (const Case& c : cases) {
    const CliResult r = train(c.args);
    ASSERT_TRUE(r.exited()) << r.describe();
    EXPECT_EQ(r.exit_code, 2) << r.describe();
    EXPECT_TRUE(contains(r.err, c.message)) << c.message << "\n" << r.describe();
  }
  EXPECT_FALSE(fs::exists(kOut));
}

TEST(TrainCli, AMissingDatasetFolderExitsOneNamingIt) {
  const CliResult r =
      train("--dataset /nonexistent/mealassist_faces --negatives /tmp --out " + kOut);
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_EQ(r.exit_code, 1) << r.describe();
  EXPECT_TRUE(contains(r.err, "/nonexistent/mealassist_faces")) << r.describe();
  EXPECT_FALSE(fs::exists(kOut));  // nothing written
}

TEST(TrainCli, AnOutOfRangeValueFailsNamingTheOption) {
  const CliResult r = train("--dataset /tmp --negatives /tmp --out " + kOut + " --stages 0");
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_NE(r.exit_code, 0) << r.describe();
  EXPECT_TRUE(contains(r.err, "--stages")) << r.describe();
  EXPECT_FALSE(fs::exists(kOut));
}

TEST(TrainCli, BadOpenScoreOptionsFailNamingThem) {
  CliResult r = train("--dataset /tmp --negatives /tmp --out " + kOut + " --open-shape 2");
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_NE(r.exit_code, 0) << r.describe();
  EXPECT_TRUE(contains(r.err, "--open-shape")) << r.describe();
  r = train("--dataset /tmp --negatives /tmp --out " + kOut + " --opening-patch 30");
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_NE(r.exit_code, 0) << r.describe();
  EXPECT_TRUE(contains(r.err, "--opening-patch")) << r.describe();
  r = train("--dataset /tmp --negatives /tmp --out " + kOut + " --lip-scale 9");
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_NE(r.exit_code, 0) << r.describe();
  EXPECT_TRUE(contains(r.err, "--lip-scale")) << r.describe();
  r = train("--dataset /tmp --negatives /tmp --out " + kOut + " --lip-levels x");
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_NE(r.exit_code, 0) << r.describe();
  EXPECT_TRUE(contains(r.err, "lip-levels")) << r.describe();
  r = train("--dataset /tmp --negatives /tmp --out " + kOut +
            " --refit-open /nonexistent/model.bin");
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_NE(r.exit_code, 0) << r.describe();
  EXPECT_TRUE(contains(r.err, "/nonexistent/model.bin")) << r.describe();
  EXPECT_FALSE(fs::exists(kOut));
}

}  // namespace
