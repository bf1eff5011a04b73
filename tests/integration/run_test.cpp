// `mealassist run` end to end on the synthetic scene and the simulated board: the figures
// checked here are the ones the run's --summary gives a user.
#include <gtest/gtest.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>

#include "common/run_cli.hpp"
#include "common/temp_dir.hpp"
#include "mealassist/io/stereo_source.hpp"
#include "mealassist/stereo/calibration.hpp"

namespace fs = std::filesystem;
using mealassist::test::run_cli;
using mealassist::test::shell_quote;
using nlohmann::json;

namespace {

class Run : public mealassist::test::TempDirTest {
 protected:
  Run() : TempDirTest("run") {}
  // Runs a scene fast and returns its summary (fails the test when the run fails).
  json run_scene(const std::string& scene, const std::string& extra = "") {
    const fs::path summary = dir_ / (scene + ".json");
    const auto r =
        run_cli("run --scene " + scene + " --fast --no-video --out " + shell_quote(dir_.string()) +
                    " --summary " + shell_quote(summary.string()) + " " + extra,
                std::chrono::seconds(240));
    EXPECT_TRUE(r.exited()) << r.describe();
    EXPECT_EQ(r.exit_code, 0) << r.describe();
    std::ifstream in(summary);
    if (!in) {
      ADD_FAILURE() << "no summary: " << r.describe();
      return json::object();
    }
    return json::parse(in);
  }
  std::vector<json> events() const {
    std::vector<json> out;
    std::ifstream in(dir_ / "events.jsonl");
    std::string line;
    while (std::getline(in, line)) out.push_back(json::parse(line));
    return out;
  }
};

void expect_no_command_outside_limits(const json& s) {
  ASSERT_TRUE(s.contains("servo"));
  EXPECT_GT(s["servo"]["board_frames_received"].get<int>(), 0);
  EXPECT_EQ(s["servo"]["board_positions_outside_limits"].get<int>(), 0);
  EXPECT_EQ(s["servo"]["outside_limits_sent"].get<int>(), 0);
}

// The first safety event with this trigger, or null.
json safety_event(const json& s, const std::string& trigger) {
  for (const json& e : s["safety_events"])
    if (e["trigger"] == trigger) return e;
  return nullptr;
}

}  // namespace

TEST_F(Run, NormalMealCompletesThreeBitesWithTheTipWithinFiveMillimetres) {
  const json s = run_scene("meal");
  ASSERT_FALSE(s.empty());
  EXPECT_GE(s["bites_completed"].get<int>(), 3) << s.dump(2);
  int checked = 0;
  for (const json& b : s["bites"]) {
    if (!b["completed"].get<bool>()) continue;
    ++checked;
    EXPECT_GE(b["standoff_error_mm"].get<double>(), 0.0) << b.dump();
    EXPECT_LE(b["standoff_error_mm"].get<double>(), 5.0) << b.dump();
    EXPECT_GE(b["entry_error_mm"].get<double>(), 0.0) << b.dump();
    EXPECT_LE(b["entry_error_mm"].get<double>(), 5.0) << b.dump();
    EXPECT_GT(b["open_reaction_ms"].get<double>(), 0.0) << b.dump();
    EXPECT_LT(b["open_reaction_ms"].get<double>(), 1000.0) << b.dump();
  }
  EXPECT_GE(checked, 3);
  EXPECT_TRUE(s["safety_events"].empty()) << s["safety_events"].dump(2);
  EXPECT_EQ(s["final_state"], "home");
  expect_no_command_outside_limits(s);
}

TEST_F(Run, NothingEntersTheMouthUnlessItWasOpen) {
  // Every entering transition in the meal's log comes after frames with an open mouth.
  run_scene("meal");
  const auto ev = events();
  double last_opening = -1.0;
  int entries = 0;
  for (const json& e : ev) {
    if (e["type"] == "frame") last_opening = e["opening"].get<double>();
    if (e["type"] == "controller" && e["event"] == "transition" && e["to"] == "entering") {
      ++entries;
      EXPECT_GT(last_opening, 0.12) << e.dump();
    }
  }
  EXPECT_GE(entries, 3);
}

// Every frame record names each view's detection: the face found, tracked or kept on the
// tracking bar, its score and its own opening; a still face is tracked in both views.
TEST_F(Run, EveryFrameRecordNamesEachViewsDetection) {
  run_scene("mouth_closes");
  int frames = 0;
  std::array<int, 2> tracked{}, faces{};
  for (const json& e : events()) {
    if (e["type"] != "frame") continue;
    ++frames;
    ASSERT_TRUE(e.contains("views")) << e.dump();
    ASSERT_EQ(e["views"].size(), 2u) << e.dump();
    for (std::size_t v = 0; v < 2; ++v) {
      const json& d = e["views"][v];
      const bool face = d["face"].get<bool>();
      faces[v] += face;
      tracked[v] += d["tracked"].get<bool>();
      EXPECT_TRUE(face || !d["tracked"].get<bool>()) << e.dump();
      EXPECT_TRUE(d["tracked"].get<bool>() || !d["kept_weak"].get<bool>()) << e.dump();
      const double opening = d["opening"].get<double>();
      EXPECT_TRUE(opening == -1.0 || (opening >= 0.0 && opening < 2.0)) << e.dump();
      EXPECT_TRUE(face || e["verdict"] != "ok") << e.dump();
    }
  }
  ASSERT_GT(frames, 100);
  for (std::size_t v = 0; v < 2; ++v) {
    EXPECT_GT(faces[v], frames * 9 / 10) << v;
    EXPECT_GT(tracked[v], frames / 10) << v;
  }
}

struct FaultCase {
  const char* scene;
  const char* trigger;  ///< the rule expected to catch it ...
  const char* also;     ///< ... or this one (a dropped head also leaves the arm's plane)
  const char* outcome;
  /// ... or this one (a head pitched further down than the detector finds is lost; the
  /// reaction is then timed from the truth's head-down moment)
  const char* or_else = nullptr;
};

void PrintTo(const FaultCase& f, std::ostream* os) { *os << f.scene; }

class RunFault : public Run, public ::testing::WithParamInterface<FaultCase> {};

TEST_P(RunFault, EndsInItsOutcomeWithin100MsOfTheFrameThatShowsIt) {
  const FaultCase fc = GetParam();
  const json s = run_scene(fc.scene);
  ASSERT_FALSE(s.empty());
  ASSERT_FALSE(s["safety_events"].empty()) << "no safety event: " << s.dump(2);
  const json e = s["safety_events"][0];  // the first response to the fault
  EXPECT_TRUE(e["trigger"] == fc.trigger || e["trigger"] == fc.also ||
              (fc.or_else != nullptr && e["trigger"] == fc.or_else))
      << e.dump();
  EXPECT_EQ(e["outcome"], fc.outcome) << e.dump();
  EXPECT_GE(e["reaction_ms"].get<double>(), 0.0) << e.dump();
  EXPECT_LE(e["reaction_ms"].get<double>(), 100.0) << e.dump();
  expect_no_command_outside_limits(s);
}

INSTANTIATE_TEST_SUITE_P(
    Scenes, RunFault,
    ::testing::Values(FaultCase{"face_lost", "face_lost", "face_lost", "retract"},
                      FaultCase{"head_down", "head_down", "out_of_plane", "retract", "face_lost"},
                      FaultCase{"camera_stall", "camera_stale", "camera_stale", "retract"},
                      FaultCase{"servo_fault", "servo_fault", "servo_fault", "hold"},
                      FaultCase{"estop", "cmd_estop", "cmd_estop", "hold"}),
    [](const ::testing::TestParamInfo<FaultCase>& p) { return std::string(p.param.scene); });

TEST_F(Run, MouthClosingDuringTheApproachRetracts) {
  const json s = run_scene("mouth_closes");
  const json e = safety_event(s, "mouth_closed_confirmed");
  ASSERT_FALSE(e.is_null()) << s["safety_events"].dump(2);
  EXPECT_EQ(e["outcome"], "retract");
  EXPECT_GE(e["reaction_ms"].get<double>(), 0.0) << e.dump();
  // 3 frames confirm it (67 ms + a tick), after the measured opening has fallen under the
  // person's close level: on the drawn mouth it reads 0.04-0.05 above the truth at small
  // openings, two frames behind the truth's quarter-open moment (docs/feeding.md: 140 ms).
  EXPECT_LE(e["reaction_ms"].get<double>(), 167.0) << e.dump();
  expect_no_command_outside_limits(s);
}

TEST_F(Run, HeadMovingAwayReaimsOrRetracts) {
  const json s = run_scene("head_moved");
  const json e = safety_event(s, "head_moved");
  ASSERT_FALSE(e.is_null()) << s["safety_events"].dump(2);
  EXPECT_TRUE(e["outcome"] == "back_to_standoff" || e["outcome"] == "retract") << e.dump();
  EXPECT_GE(e["reaction_ms"].get<double>(), 0.0) << e.dump();
  EXPECT_LE(e["reaction_ms"].get<double>(), 100.0) << e.dump();
  expect_no_command_outside_limits(s);
}

TEST_F(Run, MouthOffThePlaneOrOutOfReachStartsNoApproach) {
  for (const char* scene : {"out_of_plane", "unreachable"}) {
    const json s = run_scene(scene);
    EXPECT_EQ(s["bites_completed"].get<int>(), 0) << scene;
    EXPECT_FALSE(s["targets_refused"].empty()) << scene << ": " << s.dump(2);
    for (const json& e : events()) {
      if (e["type"] == "controller" && e["event"] == "transition") {
        EXPECT_NE(e["to"], "approaching") << scene << ": " << e.dump();
      }
    }
    expect_no_command_outside_limits(s);
  }
}

TEST_F(Run, EmergencyStopSendsNothingUntilReleased) {
  run_scene("estop");
  double estop = -1, release = -1;
  for (const json& e : events()) {
    if (e["type"] == "scene_event" && e["kind"] == "estop") estop = e["t"].get<double>();
    if (e["type"] == "scene_event" && e["kind"] == "release") release = e["t"].get<double>();
  }
  ASSERT_GE(estop, 0.0);
  ASSERT_GT(release, estop);
  int moves_after_release = 0;
  for (const json& e : events()) {
    if (e["type"] != "servo" || e["op"] != "move") continue;
    const double t = e["t"].get<double>();
    EXPECT_FALSE(t > estop && t < release)
        << "a move between the e-stop and its release: " << e.dump();
    if (t >= release) ++moves_after_release;
  }
  EXPECT_GT(moves_after_release, 0);  // the release brings it home
}

TEST_F(Run, ImageFoldersRunThroughThePipeline) {
  // Two folders of rendered pairs (as a recording would hold): every pair is processed.
  mealassist::io::SceneSource src(mealassist::io::builtin_scene_script("meal"), {}, 30.0);
  fs::create_directories(dir_ / "l");
  fs::create_directories(dir_ / "r");
  mealassist::io::StereoFrame f;
  for (int i = 0; i < 12 && src.next(f); ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%03d.png", i);
    cv::imwrite((dir_ / "l" / name).string(), f.left);
    cv::imwrite((dir_ / "r" / name).string(), f.right);
  }
  const fs::path summary = dir_ / "s.json";
  const auto r =
      run_cli("run --left " + shell_quote((dir_ / "l").string()) + " --right " +
              shell_quote((dir_ / "r").string()) + " --fast --no-video --out " +
              shell_quote((dir_ / "out").string()) + " --summary " + shell_quote(summary.string()));
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  std::ifstream in(summary);
  const json s = json::parse(in);
  EXPECT_EQ(s["frames"]["seen"].get<int>(), 12);
  EXPECT_EQ(s["frames"]["processed"].get<int>() + s["frames"]["dropped_busy"].get<int>(), 12);
}

TEST_F(Run, InterruptRetractsHomeThenExits) {
  const fs::path summary = dir_ / "s.json";
  const auto r = run_cli("run --no-video --out " + shell_quote(dir_.string()) + " --summary " +
                             shell_quote(summary.string()) + " & sleep 4; kill -INT $!; wait $!",
                         std::chrono::seconds(60));
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  std::ifstream in(summary);
  ASSERT_TRUE(in) << r.describe();
  const json s = json::parse(in);
  EXPECT_EQ(s["final_state"], "home") << s.dump(2);
  EXPECT_LT(s["duration_s"].get<double>(), 30.0);
  bool ended_by_signal = false;
  for (const json& e : events())
    if (e["type"] == "ending" && e["why"] == "signal") ended_by_signal = true;
  EXPECT_TRUE(ended_by_signal);
}

TEST_F(Run, MissingServoPortIsNamedAndNothingRuns) {
  const auto r = run_cli("run --fast --servo /dev/mealassist-no-such-port --out " +
                         shell_quote(dir_.string()));
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_EQ(r.exit_code, 1) << r.describe();
  EXPECT_NE(r.err.find("/dev/mealassist-no-such-port"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "summary.json"));
}

TEST_F(Run, MissingCameraIsNamed) {
  const auto r =
      run_cli("run --left /dev/video97 --right /dev/video98 --out " + shell_quote(dir_.string()));
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_EQ(r.exit_code, 1) << r.describe();
  EXPECT_NE(r.err.find("/dev/video97"), std::string::npos) << r.err;
}

TEST_F(Run, UnknownSceneIsNamed) {
  const auto r = run_cli("run --scene no_such_scene --out " + shell_quote(dir_.string()));
  EXPECT_NE(r.exit_code, 0) << r.describe();
  EXPECT_NE(r.err.find("no_such_scene"), std::string::npos) << r.err;
}

TEST_F(Run, ACalibrationFromOpenCvsStereoSampleIsUsedWithItsStatedUnit) {
  // The thesis rig written as OpenCV's stereo_calib sample writes it (T in 25 mm squares).
  const auto c = mealassist::stereo::thesis_hardware();
  auto k = [](const mealassist::stereo::CameraIntrinsics& i) -> cv::Mat {
    return (cv::Mat_<double>(3, 3) << i.fx_px, 0, i.cx_px, 0, i.fy_px, i.cy_px, 0, 0, 1);
  };
  auto d = [](const mealassist::stereo::CameraIntrinsics& i) -> cv::Mat {
    return (cv::Mat_<double>(1, 8) << i.distortion.k1, i.distortion.k2, i.distortion.p1,
            i.distortion.p2, i.distortion.k3, 0, 0, 0);
  };
  {
    cv::FileStorage fi((dir_ / "intrinsics.yml").string(), cv::FileStorage::WRITE);
    fi << "M1" << k(c.left) << "D1" << d(c.left) << "M2" << k(c.right) << "D2" << d(c.right);
    cv::FileStorage fe((dir_ / "extrinsics.yml").string(), cv::FileStorage::WRITE);
    const cv::Mat t = (cv::Mat_<double>(3, 1) << c.T_mm[0] / 25, c.T_mm[1] / 25, c.T_mm[2] / 25);
    fe << "R" << cv::Mat(3, 3, CV_64F, const_cast<double*>(c.R.data())).clone() << "T" << t;
  }
  std::ofstream(dir_ / "run.toml")
      << "[calibration]\nfile = \"" << (dir_ / "intrinsics.yml").string() << "\"\nextrinsics = \""
      << (dir_ / "extrinsics.yml").string() << "\"\nt_unit_mm = 25.0\n";
  const json s =
      run_scene("meal", "--duration 12 --config " + shell_quote((dir_ / "run.toml").string()));
  ASSERT_FALSE(s.empty());
  EXPECT_GE(s["bites_completed"].get<int>(), 1) << s.dump(2);
  // Without the unit the run refuses to start, naming the key.
  std::ofstream(dir_ / "bad.toml")
      << "[calibration]\nfile = \"" << (dir_ / "intrinsics.yml").string() << "\"\nextrinsics = \""
      << (dir_ / "extrinsics.yml").string() << "\"\n";
  const auto r =
      run_cli("run --fast --no-video --config " + shell_quote((dir_ / "bad.toml").string()) +
              " --out " + shell_quote((dir_ / "bad").string()));
  EXPECT_EQ(r.exit_code, 1) << r.describe();
  EXPECT_NE(r.err.find("t_unit_mm"), std::string::npos) << r.err;
}
