// mealassist replay: the feeding loop again on a recording made by `mealassist run --record`,
// on its recorded timestamps with the simulated board (deterministic), writing the annotated
// video, the summary, the event log and (--report) the HTML report.
#include <csignal>
#include <filesystem>
#include <iostream>

#include "commands.hpp"
#include "mealassist/app/feeding_run.hpp"
#include "mealassist/common/args.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/io/recording.hpp"

namespace mealassist::app {

namespace {

namespace fs = std::filesystem;

const char* kHelp =
    "usage: mealassist replay DIR [--report FILE] [--out DIR] [--summary FILE] [--no-video]\n"
    "\n"
    "Runs the feeding loop again on a recording made by `mealassist run --record DIR`: the\n"
    "recorded pairs on their recorded timestamps, the recorded configuration and calibration,\n"
    "the simulated servo board, the recorded scene events and dashboard commands at their\n"
    "times. As fast as the machine goes; the same recording always gives the same result.\n"
    "A recording that was cut off replays up to its last complete pair and says where it stopped.\n"
    "\n"
    "  --report FILE     write an HTML report (plots, state timeline, latency, safety events)\n"
    "  --out DIR         summary.json, events.jsonl and run.avi go here (out/replay)\n"
    "  --summary FILE    the JSON summary here instead\n"
    "  --no-video        do not write the annotated video\n";

}  // namespace

int cmd_replay(const Argv& argv) {
  const Args args(argv, {"report", "out", "summary"}, {"no-video", "help"}, {{"-h", "--help"}});
  if (args.has("help")) {
    std::cout << kHelp;
    return 0;
  }
  if (args.positional().size() != 1) throw UsageError("give one recording folder");
  const std::string dir = args.positional()[0];
  const io::RecordingInfo info =
      io::read_recording_info(dir);  // a clear IoError for a non-recording
  const fs::path cfg = fs::path(dir) / "config.toml";
  std::error_code ec;
  if (!fs::is_regular_file(cfg, ec))
    throw IoError(dir + ": the recording has no configuration (config.toml)");
  RunOptions o;
  o.config = load_run_config(cfg.string());
  RunConfig& c = o.config;
  if (!c.calib_file.empty()) c.calib_file = (fs::path(dir) / c.calib_file).string();
  c.calib_extrinsics.clear();
  c.left.clear();
  c.right.clear();
  c.port = "sim";
  c.realtime = false;
  c.out_dir = args.get_or("out", "out/replay");
  if (args.has("no-video")) c.video = false;
  if (fs::exists(c.out_dir, ec) && fs::equivalent(c.out_dir, dir, ec))
    throw UsageError("--out must not be the recording folder (its event log would be overwritten)");
  o.summary_path = args.get_or("summary", "");
  o.report_path = args.get_or("report", "");
  o.replay_dir = dir;
  signal(SIGXFSZ, SIG_IGN);
  const RunResult r = run_feeding(o);
  if (!r.report_path.empty()) std::cout << "mealassist replay: report " << r.report_path << "\n";
  if (!info.complete || !r.replay_note.empty())
    std::cout << "mealassist replay: the recording is cut off; replayed up to where it ends\n";
  if (r.commands_outside_limits > 0) {
    std::cerr << "mealassist replay: " << r.commands_outside_limits
              << " servo commands left the safe range: this is a defect, report it\n";
    return 1;
  }
  return 0;
}

}  // namespace mealassist::app
