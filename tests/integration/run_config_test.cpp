// The run's configuration file: every key documented, bad values named with key and range.
#include "mealassist/app/run_config.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "common/run_cli.hpp"
#include "common/temp_dir.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/vision/align.hpp"

using nlohmann::json;

namespace fs = std::filesystem;
using mealassist::ConfigError;
using mealassist::app::parse_run_config;

namespace {

std::string error_of(const std::string& toml) {
  try {
    parse_run_config(toml, "test.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(RunConfig, DefaultsAreValidAndTheDefaultFileReadsBackToThem) {
  const auto c = parse_run_config(mealassist::app::default_config_toml(), "defaults.toml");
  const auto d = mealassist::app::default_run_config();
  EXPECT_EQ(c.controller.pause_s, d.controller.pause_s);
  EXPECT_EQ(c.bus.ids, d.bus.ids);
  EXPECT_EQ(c.bus.reply_timeout, d.bus.reply_timeout);
  EXPECT_EQ(c.arm.camera_to_arm.translation_mm, d.arm.camera_to_arm.translation_mm);
}

TEST(RunConfig, ValuesOverrideTheDefaults) {
  const auto c = parse_run_config(
      "[controller]\npause_s = 2.5\nconfirm_frames = 5\n[servo]\nprotocol = "
      "\"rcb4\"\nreply_timeout_ms = 50\n"
      "[arm]\nplane_below_cameras_mm = 60.0\n",
      "t.toml");
  EXPECT_DOUBLE_EQ(c.controller.pause_s, 2.5);
  EXPECT_EQ(c.controller.confirm_frames, 5);
  EXPECT_EQ(c.bus.protocol, mealassist::servo::Protocol::kRcb4);
  EXPECT_EQ(c.bus.reply_timeout.count(), 50000);
  EXPECT_DOUBLE_EQ(c.arm.camera_to_arm.translation_mm[2], 60.0);
}

TEST(RunConfig, OutOfRangeValueNamesKeyAndRange) {
  const std::string e = error_of("[controller]\npause_s = 20\n");
  EXPECT_NE(e.find("test.toml"), std::string::npos) << e;
  EXPECT_NE(e.find("controller.pause_s"), std::string::npos) << e;
  EXPECT_NE(e.find("0..10"), std::string::npos) << e;
}

TEST(RunConfig, EntryDepthCannotExceedItsBound) {
  const std::string e = error_of("[controller]\nentry_depth_mm = 45\n");
  EXPECT_NE(e.find("controller.entry_depth_mm"), std::string::npos) << e;
}

TEST(RunConfig, UnknownKeysAndSectionsAreErrors) {
  EXPECT_NE(error_of("[servo]\nbaudrate = 115200\n").find("servo.baudrate"), std::string::npos);
  EXPECT_NE(error_of("[nonsense]\nx = 1\n").find("nonsense.x"), std::string::npos);
  EXPECT_NE(error_of("top = 1\n").find("top"), std::string::npos);
}

TEST(RunConfig, WrongTypesAreNamed) {
  EXPECT_NE(error_of("[controller]\npause_s = \"long\"\n").find("must be a number"),
            std::string::npos);
  EXPECT_NE(error_of("[controller]\nconfirm_frames = 2.5\n").find("whole number"),
            std::string::npos);
  EXPECT_NE(error_of("[run]\nvideo = 1\n").find("true or false"), std::string::npos);
  EXPECT_NE(error_of("[servo]\nprotocol = \"can\"\n").find("ics | rcb4"), std::string::npos);
  EXPECT_NE(error_of("[servo]\nids = [1, 2, 99]\n").find("servo.ids"), std::string::npos);
}

TEST(RunConfig, CrossChecksAreNamed) {
  EXPECT_NE(error_of("[controller]\nopen_on = 0.1\nopen_off = 0.2\n").find("open_off"),
            std::string::npos);
  EXPECT_NE(error_of("[arm]\nsafe_min_counts = 9000\nsafe_max_counts = 8000\n").find("safe"),
            std::string::npos);
  EXPECT_NE(error_of("[servo]\nids = [1, 2]\n").find("servo.ids"), std::string::npos);
  EXPECT_NE(error_of("[arm]\nhome_x_mm = 0.0\nhome_y_mm = 0.0\n"), "");
}

TEST(RunConfig, BrokenTomlNamesTheLine) {
  const std::string e = error_of("[controller]\npause_s = = 1\n");
  EXPECT_NE(e.find("test.toml:2"), std::string::npos) << e;
  std::string deep = "a = ";
  for (int i = 0; i < 5000; ++i) deep += "[";
  EXPECT_NE(error_of(deep), "");  // refused, not a crash
}

TEST(RunConfig, EveryKeyIsDocumented) {
  std::ifstream in(MEALASSIST_SOURCE_DIR "/docs/configuration.md");
  ASSERT_TRUE(in) << "docs/configuration.md is missing";
  std::stringstream ss;
  ss << in.rdbuf();
  for (const auto& k : mealassist::app::config_keys())
    EXPECT_NE(ss.str().find("`" + k.key + "`"), std::string::npos)
        << k.key << " is not in docs/configuration.md";
}

class RunConfigCli : public mealassist::test::TempDirTest {
 protected:
  RunConfigCli() : TempDirTest("runcfg") {}
  // Two seconds of the default scene (with `config` when not empty): its frame events and
  // summary (both empty when the run did not exit with 0, which is a test failure).
  void short_run(const fs::path& config, std::vector<json>& frames, json& summary) {
    frames.clear();
    summary = json{};
    const auto r = mealassist::test::run_cli(
        "run --fast --no-video --duration 2 --out " + mealassist::test::shell_quote(dir_.string()) +
        (config.empty() ? std::string()
                        : " --config " + mealassist::test::shell_quote(config.string())));
    EXPECT_TRUE(r.exited() && r.exit_code == 0) << r.describe();
    if (!r.exited() || r.exit_code != 0) return;
    std::ifstream ev(dir_ / "events.jsonl");
    for (std::string line; std::getline(ev, line);) {
      json e = json::parse(line);
      if (e["type"] == "frame") frames.push_back(std::move(e));
    }
    std::ifstream in(dir_ / "summary.json");
    summary = json::parse(in);
  }
};

TEST_F(RunConfigCli, BadFileExitsNonZeroNamingTheKeyAndNothingMoves) {
  const fs::path cfg = dir_ / "bad.toml";
  std::ofstream(cfg) << "[controller]\nstandoff_mm = 500\n";
  const auto r =
      mealassist::test::run_cli("run --config " + mealassist::test::shell_quote(cfg.string()) +
                                " --fast --out " + mealassist::test::shell_quote(dir_.string()));
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_EQ(r.exit_code, 1) << r.describe();
  EXPECT_NE(r.err.find("controller.standoff_mm"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "events.jsonl"));
}

TEST(RunConfig, AnAlignmentModelGoesWithTheDefaultPresetOnly) {
  EXPECT_EQ(error_of("[detector]\nmodel = \"m.bin\"\n"), "");
  EXPECT_NE(error_of("[detector]\npreset = \"thesis\"\nmodel = \"m.bin\"\n").find("detector.model"),
            std::string::npos);
}

TEST(RunConfig, TheLipStartGoesWithTheDefaultPresetOnlyAndStaysInZeroToOne) {
  EXPECT_EQ(error_of("[detector]\nlip_start = 1\n"), "");
  EXPECT_NE(error_of("[detector]\npreset = \"thesis\"\nlip_start = 1\n").find("detector.lip_start"),
            std::string::npos);
  EXPECT_NE(error_of("[detector]\nlip_start = 1.5\n").find("detector.lip_start"),
            std::string::npos);
}

// The lip trees from the 68-point trees' lips: the same frames read other openings, and the
// summary says which start was used.
TEST_F(RunConfigCli, TheRunUsesTheLipStartItIsGiven) {
  const fs::path cfg = dir_ / "lips.toml";
  std::ofstream(cfg) << "[detector]\nlip_start = 1\n";
  std::vector<std::vector<double>> openings;
  for (const bool own : {false, true}) {
    std::vector<json> frames;
    json summary;
    short_run(own ? cfg : fs::path(), frames, summary);
    ASSERT_FALSE(summary.empty());
    openings.emplace_back();
    for (const json& e : frames) openings.back().push_back(e.value("opening", -1.0));
    EXPECT_DOUBLE_EQ(summary["detector"]["lip_start"].get<double>(), own ? 1.0 : 0.0);
  }
  ASSERT_EQ(openings[0].size(), openings[1].size());
  ASSERT_GT(openings[0].size(), 30u);
  int differ = 0;
  for (std::size_t i = 0; i < openings[0].size(); ++i)
    differ += openings[0][i] >= 0 && openings[1][i] >= 0 && openings[0][i] != openings[1][i];
  EXPECT_GT(differ, 10) << "the lip start did not reach the detector";
}

TEST_F(RunConfigCli, AFileThatIsNotAnAlignmentModelStopsTheRunBeforeAnythingMoves) {
  const fs::path junk = dir_ / "junk.bin";
  std::ofstream(junk) << "not a model";
  const fs::path cfg = dir_ / "model.toml";
  std::ofstream(cfg) << "[detector]\nmodel = \"" << junk.string() << "\"\n";
  const auto r = mealassist::test::run_cli(
      "run --config " + mealassist::test::shell_quote(cfg.string()) + " --fast --no-video --out " +
      mealassist::test::shell_quote(dir_.string()));
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_EQ(r.exit_code, 1) << r.describe();
  EXPECT_NE(r.err.find("junk.bin"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "summary.json"));
}

TEST_F(RunConfigCli, TheRunUsesTheAlignmentModelItIsGiven) {
  // The built-in model with a face score no face passes: the run sees no face at all.
  mealassist::vision::AlignModel m = mealassist::vision::AlignModel::builtin();
  m.face_threshold = 1e6;
  const auto bytes = m.serialize();
  const fs::path model = dir_ / "blind.bin";
  std::ofstream(model, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
  const fs::path cfg = dir_ / "model.toml";
  std::ofstream(cfg) << "[detector]\nmodel = \"" << model.string() << "\"\n";
  for (const bool blind : {false, true}) {
    std::vector<json> events;
    json summary;
    short_run(blind ? cfg : fs::path(), events, summary);
    ASSERT_FALSE(summary.empty());
    int frames = 0, faces = 0;
    for (const json& e : events) {
      ++frames;
      if (e.value("verdict", std::string()).rfind("no_face_", 0) != 0) ++faces;
    }
    EXPECT_GT(frames, 30);
    if (blind) {
      EXPECT_EQ(faces, 0) << "the model's face score was not used";
    } else {
      EXPECT_GT(faces, frames / 2) << "the built-in model finds the drawn face";
    }
    std::ifstream in(dir_ / "summary.json");
    std::stringstream ss;
    ss << in.rdbuf();
    EXPECT_EQ(ss.str().find("blind.bin") != std::string::npos, blind) << ss.str().substr(0, 400);
  }
}

TEST_F(RunConfigCli, ADirectoryOrMissingFileIsNotAConfig) {
  const auto r =
      mealassist::test::run_cli("run --config " + mealassist::test::shell_quote(dir_.string()));
  EXPECT_EQ(r.exit_code, 1) << r.describe();
  EXPECT_NE(r.err.find("not a readable configuration file"), std::string::npos) << r.err;
}

TEST(RunConfig, TheShippedExampleFileIsTheCurrentDefaults) {
  std::ifstream in(MEALASSIST_SOURCE_DIR "/config/mealassist.toml");
  ASSERT_TRUE(in) << "config/mealassist.toml is missing";
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str(), mealassist::app::default_config_toml())
      << "regenerate it: build/mealassist run --print-config > config/mealassist.toml";
}

TEST_F(RunConfigCli, TheFileSizeLimitCanBeChangedByTheEnvironment) {
  const fs::path cfg = dir_ / "ok.toml";
  std::ofstream(cfg) << "# a comment long enough to pass one hundred bytes "
                        "..........................................\n"
                        "[controller]\npause_s = 1.0\n";
  ::setenv("MEALASSIST_MAX_FILE_BYTES", "100", 1);
  const std::string args = "run --config " + mealassist::test::shell_quote(cfg.string()) +
                           " --fast --no-video --duration 0.5 --out " +
                           mealassist::test::shell_quote(dir_.string());
  const auto r = mealassist::test::run_cli(args);
  ::unsetenv("MEALASSIST_MAX_FILE_BYTES");
  EXPECT_EQ(r.exit_code, 1) << r.describe();
  EXPECT_NE(r.err.find("larger than 100 bytes"), std::string::npos) << r.err;
  const auto ok = mealassist::test::run_cli(args);
  EXPECT_EQ(ok.exit_code, 0) << ok.describe();
}

TEST(RunConfig, TheConfigurationInForceReadsBackToTheSameValuesToTheLastBit) {
  auto c = mealassist::app::default_run_config();
  c.controller.standoff_mm = 20.0 + 1.0 / 3.0;
  c.controller.pause_s = 0.1 + 0.2;  // 0.30000000000000004
  c.perception.mouth_depth_offset_mm = 4.000000000000001;
  c.calib_file = "my \"rig\" \\ calib.yaml";
  c.preset = "thesis";
  const std::string text = mealassist::app::config_toml(c);
  const auto back = parse_run_config(text, "in_force.toml");
  EXPECT_EQ(back.controller.standoff_mm, c.controller.standoff_mm);
  EXPECT_EQ(back.controller.pause_s, c.controller.pause_s);
  EXPECT_EQ(back.perception.mouth_depth_offset_mm, c.perception.mouth_depth_offset_mm);
  EXPECT_EQ(back.calib_file, c.calib_file);
  EXPECT_EQ(back.preset, "thesis");
  EXPECT_EQ(mealassist::app::config_toml(back), text);
}
