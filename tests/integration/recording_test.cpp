// `mealassist run --record` and `mealassist replay` end to end: a short synthetic meal
// recorded on simulated time replays with the same detections and the same controller
// decisions; a recording cut off mid-write replays up to where it ends; a folder that is no
// recording is refused with a message; a write error (a file-size limit standing for a full
// disk) is reported while the run goes on; the HTML report holds its plots and safety events.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "common/run_cli.hpp"
#include "common/temp_dir.hpp"

namespace fs = std::filesystem;
using mealassist::test::run_cli;
using mealassist::test::shell_quote;
using nlohmann::json;

namespace {

std::vector<json> read_events(const fs::path& p) {
  std::vector<json> out;
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line)) out.push_back(json::parse(line));
  return out;
}

json read_json(const fs::path& p) {
  std::ifstream in(p);
  if (!in) return json::object();
  return json::parse(in);
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// What the loop decided and measured, in order: each processed pair's detections (verdict, 3D
// mouth, opening, both views' mouth pixels, state), each controller event, goal and servo frame.
std::vector<std::string> decisions(const std::vector<json>& events) {
  std::vector<std::string> out;
  for (const json& e : events) {
    const std::string type = e["type"];
    if (type == "frame")
      out.push_back(json{type, e["t"], e["frame"], e["verdict"], e["mouth"], e["opening"],
                         e["mouth_px"], e["state"]}
                        .dump());
    else if (type == "controller")
      out.push_back(json{type, e["t"], e["event"], e["from"], e["to"], e["trigger"]}.dump());
    else if (type == "goal")
      out.push_back(json{type, e["t"], e["kind"], e["tip"], e["refused"]}.dump());
    else if (type == "servo")
      out.push_back(json{type, e["t"], e["tx"]}.dump());
  }
  return out;
}

// One recording shared by the tests: the emergency-stop scene's first 7 s on simulated time
// (a bite's approach, pause and entry, the e-stop at 6.4 s), recorded.
class Recorded : public ::testing::Test {
 protected:
  static fs::path root() {
    return fs::temp_directory_path() / ("mealassist_recorded_" + std::to_string(::getpid()));
  }
  static fs::path rec() { return root() / "rec"; }
  static fs::path run_out() { return root() / "run"; }
  static void SetUpTestSuite() {
    fs::remove_all(root());
    fs::create_directories(root());
    record_result_ =
        run_cli("run --scene estop --fast --duration 7 --no-video --out " +
                    shell_quote(run_out().string()) + " --record " + shell_quote(rec().string()),
                std::chrono::seconds(240));
  }
  static void TearDownTestSuite() { fs::remove_all(root()); }
  void SetUp() override {
    ASSERT_TRUE(record_result_.exited()) << record_result_.describe();
    ASSERT_EQ(record_result_.exit_code, 0) << record_result_.describe();
  }
  // A copy of the recording whose frames are hard links (cheap), to cut off.
  static fs::path copy_recording(const std::string& name) {
    const fs::path d = root() / name;
    fs::remove_all(d);
    fs::create_directories(d / "frames");
    for (const char* f :
         {"recording.json", "frames.csv", "config.toml", "calib.yaml", "events.jsonl"})
      fs::copy_file(rec() / f, d / f);
    for (const auto& e : fs::directory_iterator(rec() / "frames"))
      fs::create_hard_link(e.path(), d / "frames" / e.path().filename());
    return d;
  }
  static mealassist::test::CliResult record_result_;
};
mealassist::test::CliResult Recorded::record_result_;

TEST_F(Recorded, TheFolderHoldsEveryPairTheConfigurationTheCalibrationAndTheLog) {
  const json m = read_json(rec() / "recording.json");
  EXPECT_EQ(m["format"], "mealassist-recording");
  EXPECT_TRUE(m["complete"].get<bool>());
  EXPECT_EQ(m["pairs_dropped"].get<int>(), 0);  // simulated time: the loop waits for the writer
  EXPECT_EQ(m["write_errors"].get<int>(), 0);
  const json s = read_json(run_out() / "summary.json");
  EXPECT_EQ(m["pairs_written"].get<int>(), s["frames"]["processed"].get<int>());
  EXPECT_EQ(s["recording"]["pairs_written"], m["pairs_written"]);
  for (const char* f : {"config.toml", "calib.yaml", "events.jsonl", "frames.csv"})
    EXPECT_TRUE(fs::is_regular_file(rec() / f)) << f;
  EXPECT_TRUE(fs::is_regular_file(rec() / "frames" / "000000_L.png"));
  EXPECT_TRUE(fs::is_regular_file(rec() / "frames" / "000000_R.png"));
  EXPECT_TRUE(fs::exists(run_out() / "events.jsonl"));  // a link to the recording's log
}

TEST_F(Recorded, ReplayGivesTheSameDetectionsAndTheSameControllerDecisions) {
  const fs::path out = root() / "replay";
  const fs::path report = root() / "replay.html";
  const auto r =
      run_cli("replay " + shell_quote(rec().string()) + " --no-video --out " +
                  shell_quote(out.string()) + " --report " + shell_quote(report.string()),
              std::chrono::seconds(240));
  ASSERT_TRUE(r.exited()) << r.describe();
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  const std::vector<std::string> a = decisions(read_events(rec() / "events.jsonl"));
  const std::vector<std::string> b = decisions(read_events(out / "events.jsonl"));
  ASSERT_GT(a.size(), 300u);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i], b[i]) << "record " << i;
  const json sa = read_json(run_out() / "summary.json"), sb = read_json(out / "summary.json");
  EXPECT_EQ(sa["safety_events"], sb["safety_events"]);
  EXPECT_EQ(sa["final_state"], sb["final_state"]);
  EXPECT_EQ(sa["frames"]["processed"], sb["frames"]["processed"]);
  EXPECT_EQ(sb["replay"]["stopped"], "");
  // The e-stop came from the scene's event, fed in again from the recorded log.
  bool estop = false;
  for (const json& e : sb["safety_events"]) estop = estop || e["trigger"] == "cmd_estop";
  EXPECT_TRUE(estop) << sb["safety_events"].dump();
  const std::string html = read_text(report);
  EXPECT_NE(html.find("cmd_estop"), std::string::npos);
  EXPECT_NE(html.find("data:image/jpeg;base64,"), std::string::npos);
}

TEST_F(Recorded, ACutOffRecordingReplaysUpToWhereItEndsAndSaysSo) {
  // Killed mid-write: the manifest never closed, the index cut inside a line, the last PNG partial.
  const fs::path d = copy_recording("cut");
  json m = read_json(d / "recording.json");
  m["complete"] = false;
  for (const char* k : {"pairs_written", "pairs_dropped", "pairs_pushed", "write_errors"})
    m.erase(k);
  std::ofstream(d / "recording.json", std::ios::trunc) << m.dump(2);
  std::string index = read_text(d / "frames.csv");
  std::size_t pos = 0;
  for (int k = 0; k < 101; ++k) pos = index.find('\n', pos) + 1;  // header + 100 pairs
  std::ofstream(d / "frames.csv", std::ios::trunc) << index.substr(0, pos + 7);
  // The kept lines' frames in order (the writer threads may append a pair or two out of
  // order); the 61st one's right view is cut to 1000 bytes.
  std::vector<int> kept;
  {
    std::istringstream in(index.substr(0, pos));
    std::string line;
    while (std::getline(in, line))
      if (!line.empty() && line[0] != '#')
        kept.push_back(std::stoi(line.substr(0, line.find(','))));
  }
  std::sort(kept.begin(), kept.end());
  ASSERT_EQ(kept.size(), 100u);
  char name[32];
  std::snprintf(name, sizeof name, "%06d_R.png", kept[60]);
  fs::remove(d / "frames" / name);  // a hard link: cut a copy
  fs::copy_file(rec() / "frames" / name, d / "frames" / name);
  fs::resize_file(d / "frames" / name, 1000);
  const fs::path out = root() / "cut_replay";
  const auto r = run_cli("replay " + shell_quote(d.string()) + " --no-video --out " +
                             shell_quote(out.string()) + " --report " +
                             shell_quote((root() / "cut.html").string()),
                         std::chrono::seconds(240));
  ASSERT_TRUE(r.exited()) << r.describe();
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  EXPECT_NE(r.err.find("cut off"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(name), std::string::npos) << r.err;
  const json s = read_json(out / "summary.json");
  EXPECT_EQ(s["frames"]["processed"].get<int>(), 60);
  EXPECT_NE(s["replay"]["stopped"].get<std::string>().find("replayed up to frame " +
                                                           std::to_string(kept[59]) + " "),
            std::string::npos)
      << s["replay"];
  // Up to the cut, the same decisions as the recorded run.
  const std::vector<json> ra = read_events(rec() / "events.jsonl"),
                          rb = read_events(out / "events.jsonl");
  std::vector<json> fa, fb;
  for (const json& e : ra)
    if (e["type"] == "frame" && e["frame"].get<int>() < kept[60]) fa.push_back(e);
  for (const json& e : rb)
    if (e["type"] == "frame") fb.push_back(e);
  ASSERT_EQ(fa.size(), fb.size());
  for (std::size_t i = 0; i < fa.size(); ++i) {
    EXPECT_EQ(fa[i]["mouth"], fb[i]["mouth"]) << i;
    EXPECT_EQ(fa[i]["state"], fb[i]["state"]) << i;
  }
  EXPECT_NE(read_text(root() / "cut.html").find("The recording is cut off"), std::string::npos);
}

TEST_F(Recorded, AnIndexCutInsideALineReplaysItsCompleteLines) {
  const fs::path d = copy_recording("cut_index");
  const std::string index = read_text(d / "frames.csv");
  std::size_t pos = 0;
  for (int k = 0; k < 41; ++k) pos = index.find('\n', pos) + 1;  // header + 40 pairs
  std::ofstream(d / "frames.csv", std::ios::trunc) << index.substr(0, pos + 12);
  const fs::path out = root() / "cut_index_replay";
  const auto r = run_cli(
      "replay " + shell_quote(d.string()) + " --no-video --out " + shell_quote(out.string()),
      std::chrono::seconds(120));
  ASSERT_TRUE(r.exited()) << r.describe();
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  EXPECT_NE(r.err.find("the index ends inside line 42"), std::string::npos) << r.err;
  EXPECT_EQ(read_json(out / "summary.json")["frames"]["processed"].get<int>(), 40);
}

class RecordKilled : public mealassist::test::TempDirTest {
 protected:
  RecordKilled() : TempDirTest("record_killed") {}
};

TEST_F(RecordKilled, ARecordingWhoseProgramWasKilledReplaysUpToItsLastCompletePair) {
  // The run is killed (SIGKILL, by the timeout) while it records: no closing manifest, the
  // index and the last PNGs as the kill left them.
  const fs::path rec = dir_ / "rec";
  const auto killed =
      run_cli("run --scene meal --fast --no-video --out " + shell_quote((dir_ / "run").string()) +
                  " --record " + shell_quote(rec.string()),
              std::chrono::seconds(5));
  ASSERT_TRUE(killed.timed_out) << killed.describe();
  ASSERT_FALSE(read_json(rec / "recording.json")["complete"].get<bool>());
  const auto r = run_cli("replay " + shell_quote(rec.string()) + " --no-video --out " +
                             shell_quote((dir_ / "replay").string()),
                         std::chrono::seconds(120));
  ASSERT_TRUE(r.exited()) << r.describe();
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  EXPECT_NE(r.out.find("the recording is cut off"), std::string::npos) << r.out;
  const json s = read_json(dir_ / "replay" / "summary.json");
  EXPECT_GT(s["frames"]["processed"].get<int>(), 0);
  EXPECT_NE(s["replay"]["stopped"].get<std::string>().find("replayed up to frame"),
            std::string::npos)
      << s["replay"];
}

class ReplayRefuses : public mealassist::test::TempDirTest {
 protected:
  ReplayRefuses() : TempDirTest("replay_refuses") {}
  // Replays `dir`; expects exit 1, no crash, and `words` in the message.
  void expect_refused(const fs::path& dir, const std::string& words) {
    const auto r = run_cli("replay " + shell_quote(dir.string()) + " --no-video --out " +
                           shell_quote((dir_ / "o").string()));
    ASSERT_TRUE(r.exited()) << r.describe();
    EXPECT_EQ(r.exit_code, 1) << r.describe();
    EXPECT_NE(r.err.find(words), std::string::npos) << r.err;
  }
};

TEST_F(ReplayRefuses, AFolderThatIsNoRecordingWithAClearMessage) {
  expect_refused(dir_ / "missing", "not a folder");
  fs::create_directories(dir_ / "empty");
  expect_refused(dir_ / "empty", "not a mealassist recording (no recording.json)");
  fs::create_directories(dir_ / "garbage/frames");
  std::ofstream(dir_ / "garbage/recording.json") << std::string("\0\xff\xfe garbage", 12);
  std::ofstream(dir_ / "garbage/frames.csv") << "\xff\xfe\n";
  expect_refused(dir_ / "garbage", "not a readable recording manifest");
  fs::create_directories(dir_ / "noconfig");
  std::ofstream(dir_ / "noconfig/recording.json")
      << R"({"format": "mealassist-recording", "version": 1, "width_px": 640, "height_px": 480, "period_s": 0.0333})";
  expect_refused(dir_ / "noconfig", "no configuration (config.toml)");
  std::ofstream(dir_ / "noconfig/config.toml") << "[run]\nfps = 30.0\n";
  expect_refused(dir_ / "noconfig", "no index (frames.csv)");
  std::ofstream(dir_ / "noconfig/frames.csv") << "0,0,0,0,0,0,0,0,0,0,0\n";  // indexed, but no PNG
  expect_refused(dir_ / "noconfig", "000000_L.png");
}

class RecordWriteError : public mealassist::test::TempDirTest {
 protected:
  RecordWriteError() : TempDirTest("record_write_error") {}
};

TEST_F(RecordWriteError, AFullDiskIsReportedAndTheRunGoesOn) {
  // A 256 kB file-size limit stands for a full disk: every PNG (about 500 kB) fails with
  // EFBIG, the small files (manifest, configuration, log, summary) still fit.
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  rlimit lim = old;
  lim.rlim_cur = 256 * 1024;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &lim), 0);
  const auto r = run_cli("run --scene estop --fast --duration 2 --no-video --out " +
                             shell_quote((dir_ / "out").string()) + " --record " +
                             shell_quote((dir_ / "rec").string()),
                         std::chrono::seconds(120));
  setrlimit(RLIMIT_FSIZE, &old);
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_EQ(r.exit_code, 0) << r.describe();
  EXPECT_NE(r.err.find("recording: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("File too large"), std::string::npos) << r.err;
  const json s = read_json(dir_ / "out" / "summary.json");
  ASSERT_TRUE(s.contains("recording")) << s.dump();
  EXPECT_GT(s["recording"]["write_errors"].get<int>(), 50);
  EXPECT_EQ(s["recording"]["pairs_written"].get<int>(), 0);
  EXPECT_NE(s["recording"]["first_error"].get<std::string>().find("_L.png"), std::string::npos);
  EXPECT_GT(s["frames"]["processed"].get<int>(), 50);  // the loop kept going
  bool logged = false;
  for (const json& e : read_events(dir_ / "rec" / "events.jsonl"))
    logged = logged || e["type"] == "recording";
  EXPECT_TRUE(logged);
  EXPECT_TRUE(read_json(dir_ / "rec" / "recording.json")["complete"].get<bool>());
}

class RunReport : public mealassist::test::TempDirTest {
 protected:
  RunReport() : TempDirTest("run_report") {}
};

TEST_F(RunReport, ASyntheticRunsReportHoldsThePlotsAndTheSafetyEvents) {
  const fs::path report = dir_ / "report.html";
  const auto r = run_cli("run --scene face_lost --fast --no-video --out " +
                             shell_quote((dir_ / "out").string()) + " --report " +
                             shell_quote(report.string()),
                         std::chrono::seconds(240));
  ASSERT_TRUE(r.exited()) << r.describe();
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  const std::string html = read_text(report);
  ASSERT_FALSE(html.empty());
  for (const char* part :
       {"<svg", "aria-label='mouth X'", "aria-label='mouth Z'", "id='opening'", "id='states'",
        "id='latency'", "class='safety-event'", "face_lost", "data:image/jpeg;base64,", "truth Z"})
    EXPECT_NE(html.find(part), std::string::npos) << part;
  // Self-contained: no scripts, nothing fetched.
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("src='http"), std::string::npos);
  EXPECT_EQ(html.find("href="), std::string::npos);
  const json s = read_json(dir_ / "out" / "summary.json");
  std::size_t events = 0, pos = 0;
  while ((pos = html.find("class='safety-event'", pos)) != std::string::npos) ++events, ++pos;
  EXPECT_EQ(events, s["safety_events"].size());
}

}  // namespace
