// The soak scene (io/scene.hpp, soak_scene_script): its script, and a short soak run of
// `mealassist run` on it with random faults. The run must end normally with every safety
// event in a defined outcome, no servo position outside the limits, and flat memory.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "common/run_cli.hpp"
#include "common/temp_dir.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/io/scene.hpp"

namespace fs = std::filesystem;
using mealassist::test::run_cli;
using mealassist::test::shell_quote;
using nlohmann::json;
namespace io = mealassist::io;

namespace {

std::map<std::string, int> event_counts(const io::SceneScript& s) {
  std::map<std::string, int> n;
  for (const auto& e : s.events) ++n[std::string(io::to_string(e.kind))];
  return n;
}

int face_losses(const io::SceneScript& s) {
  int n = 0;
  for (std::size_t i = 1; i < s.keys.size(); ++i)
    n += s.keys[i - 1].pose.present && !s.keys[i].pose.present;
  return n;
}

}  // namespace

TEST(SoakScene, IsNamedByLengthAndSeedAndRepeatsItself) {
  const io::SceneScript a = io::builtin_scene_script("soak:600:7");
  const io::SceneScript b = io::soak_scene_script(600.0, 7);
  EXPECT_DOUBLE_EQ(a.duration_s, 600.0);
  ASSERT_EQ(a.keys.size(), b.keys.size());
  ASSERT_EQ(a.events.size(), b.events.size());
  for (std::size_t i = 0; i < a.events.size(); ++i) EXPECT_EQ(a.events[i].t_s, b.events[i].t_s);
  const io::SceneScript c = io::soak_scene_script(600.0, 8);
  EXPECT_TRUE(c.events.size() != a.events.size() || c.events.front().t_s != a.events.front().t_s);
  EXPECT_DOUBLE_EQ(io::builtin_scene_script("soak:30").duration_s, 30.0);
}

TEST(SoakScene, RefusesABadName) {
  for (const char* name : {"soak:", "soak:abc", "soak:60:", "soak:60:x", "soak:5:1", "soak:1e9:1"})
    EXPECT_THROW(io::builtin_scene_script(name), mealassist::ConfigError) << name;
}

TEST(SoakScene, AnHourHoldsEveryKindOfFaultWithFiniteCountsAndEveryStopReleased) {
  const io::SceneScript s = io::soak_scene_script(3600.0, 1);
  const auto n = event_counts(s);
  for (const char* kind : {"camera_stall", "frame_drop", "frame_corrupt", "servo_silence",
                           "servo_garbage", "estop", "release"})
    EXPECT_GT(n.count(kind) ? n.at(kind) : 0, 0) << kind;
  EXPECT_GT(face_losses(s), 5);
  int head_drops = 0;
  for (std::size_t i = 1; i < s.keys.size(); ++i)
    head_drops += s.keys[i - 1].pose.pitch_deg < 20.0 && s.keys[i].pose.pitch_deg >= 20.0;
  EXPECT_GT(head_drops, 5);
  // Every e-stop and every servo outage beyond the bus's single retry is followed by a
  // release before the next one; no outage lasts for ever.
  bool stopped = false;
  for (const auto& e : s.events) {
    if (e.kind == io::SceneEventKind::servo_silence ||
        e.kind == io::SceneEventKind::servo_garbage) {
      EXPECT_GE(e.count, 1);
      if (e.count > 1) {
        EXPECT_FALSE(stopped) << e.t_s;
        stopped = true;
      }
    } else if (e.kind == io::SceneEventKind::estop) {
      EXPECT_FALSE(stopped) << e.t_s;
      stopped = true;
    } else if (e.kind == io::SceneEventKind::release) {
      EXPECT_TRUE(stopped) << e.t_s;
      stopped = false;
    }
  }
  EXPECT_FALSE(stopped);
  // The mouth stays where the arm can feed it (scenes/meal.scene) unless the head drops.
  for (const auto& k : s.keys) {
    if (k.pose.pitch_deg >= 20.0) continue;
    EXPECT_NEAR(k.pose.mouth_y_mm, -80.0, 2.0) << k.t_s;
    EXPECT_GE(k.pose.mouth_z_mm, 499.0) << k.t_s;
    EXPECT_LE(k.pose.mouth_z_mm, 511.0) << k.t_s;
    EXPECT_LE(std::abs(k.pose.mouth_x_mm), 3.5) << k.t_s;
  }
}

class Soak : public mealassist::test::TempDirTest {
 protected:
  Soak() : TempDirTest("soak") {}
};

TEST_F(Soak, TwoMinutesOfRandomFaultsEndInDefinedOutcomesWithFlatMemory) {
  const std::string scene = "soak:120:3";
  const fs::path summary = dir_ / "summary.json";
  const auto r =
      run_cli("run --scene " + scene + " --fast --no-video --out " + shell_quote(dir_.string()) +
                  " --summary " + shell_quote(summary.string()),
              std::chrono::seconds(280));
  ASSERT_TRUE(r.exited()) << r.describe();
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  std::ifstream in(summary);
  ASSERT_TRUE(in) << r.describe();
  const json s = json::parse(in);

  EXPECT_NEAR(s["duration_s"].get<double>(), 120.0, 1.0);
  EXPECT_GE(s["bites_completed"].get<int>(), 3) << s["bites"].dump();
  // Every fault was injected: the event log names each scene event once.
  const auto expected = event_counts(io::builtin_scene_script(scene));
  std::map<std::string, int> logged;
  std::ifstream log(dir_ / "events.jsonl");
  for (std::string line; std::getline(log, line);) {
    const json e = json::parse(line);
    if (e.value("type", "") == "scene_event") ++logged[e["kind"].get<std::string>()];
  }
  EXPECT_EQ(logged, expected);
  EXPECT_GT(expected.size(), 4u);

  const std::set<std::string> outcomes = {"retract", "hold", "stay", "back_to_standoff"};
  ASSERT_FALSE(s["safety_events"].empty());
  for (const json& e : s["safety_events"]) {
    EXPECT_TRUE(outcomes.count(e["outcome"].get<std::string>())) << e.dump();
    const double reaction = e["reaction_ms"].get<double>();
    // A mouth that closes is confirmed over 3 frames (100 ms at 30 fps) before it counts.
    const double limit = e["trigger"] == "mouth_closed_confirmed" ? 200.0 : 100.0;
    if (reaction >= 0.0) {
      EXPECT_LE(reaction, limit) << e.dump();
    }
  }
  EXPECT_EQ(s["servo"]["board_positions_outside_limits"].get<int>(), 0);
  EXPECT_EQ(s["servo"]["outside_limits_sent"].get<int>(), 0);
  EXPECT_GT(s["servo"]["board_frames_received"].get<int>(), 0);

  // Memory: resident at the end within 4 MB of the value 10 s in. (Resident, not private
  // dirty: on this machine private dirty moves by some 15 MB between samples while resident
  // stays within a few hundred kB, so it cannot tell growth from the allocator's moves.)
  const json& mem = s["memory"];
  ASSERT_GE(mem.size(), 20u) << mem.dump();
  long after_10s = -1;
  for (const json& m : mem)
    if (m["t_s"].get<double>() >= 10.0) {
      after_10s = m["rss_kb"].get<long>();
      break;
    }
  const long at_end = mem.back()["rss_kb"].get<long>();
  ASSERT_GT(after_10s, 0);
  EXPECT_LE(std::abs(at_end - after_10s), 4096) << mem.dump();
}
