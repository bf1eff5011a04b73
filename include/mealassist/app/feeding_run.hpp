// `mealassist run`: the feeding loop, joining the stages at the edge:
//   source (cameras / files / synthetic scene) -> detector on both images -> observer
//   (left/right consistency, triangulation, filter) -> controller -> motion executor ->
//   servo bus (real serial port, or the simulated board on a pseudo-terminal).
// Synthetic scenes and files run on a simulated clock (paced to the wall clock with
// run.realtime, else as fast as the machine goes); cameras run on the wall clock, a capture
// thread handing over the newest pair (a pair that arrives while the previous one is still
// being processed is dropped and counted, never queued).
#pragma once

#include <atomic>
#include <string>
#include <vector>

#include "mealassist/app/run_config.hpp"
#include "mealassist/app/run_view.hpp"

namespace mealassist::app {

struct RunOptions {
  RunConfig config = default_run_config();
  std::string summary_path;                 ///< JSON summary (default: out_dir/summary.json)
  bool status_line = true;                  ///< live status line on stderr when it is a terminal
  double max_duration_s = 0.0;              ///< stop after this much run time (0: the source's end)
  const std::atomic<bool>* stop = nullptr;  ///< set by SIGINT / SIGTERM: retract, then end
  RunView* view = nullptr;                  ///< a viewer (dashboard): snapshots out, commands in
  /// Record both streams (lossless PNG pairs), their timestamps, the active configuration and
  /// the calibration into this folder, with the event log (docs/recording.md). Written by a
  /// thread of its own: pairs it has no room for are dropped and counted, a write error is
  /// reported (stderr, event log, summary) and the run goes on.
  std::string record_dir;
  int record_slots = 8;  ///< pairs the recorder may hold waiting to be written
  /// Replay this recording (io::RecordingSource) instead of the configured source, on its
  /// recorded timestamps, with the scene events, dashboard commands and the end of the run
  /// from its event log fed in at their recorded times.
  std::string replay_dir;
  /// Write the HTML report (plots, state timeline, latency histogram, safety events with
  /// thumbnails) to this file at the end.
  std::string report_path;
};

/// An input of a recorded run that is not a camera frame, fed in again by a replay.
struct ReplayInput {
  double t_s = 0.0;
  enum class Kind { scene_event, command, end } kind = Kind::scene_event;
  std::string name;  ///< the scene event's kind or the command's name; end: signal | duration
  int count = 0;     ///< servo_silence / servo_garbage: replies
};

/// The inputs in a recording's event log (events.jsonl), in order. A line that is cut off or
/// unreadable ends the list (a recording cut off while being written).
std::vector<ReplayInput> read_replay_inputs(const std::string& events_path);

/// What the run ended with (the summary has the details).
struct RunResult {
  int bites = 0;
  int safety_events = 0;
  int commands_outside_limits =
      0;                       ///< servo frames whose positions left the safe range (must be 0)
  bool ended_stopped = false;  ///< the run ended in the stopped state (e-stop / servo fault)
  std::string summary_path;
  std::string report_path;  ///< the HTML report ("" when none was asked for)
  std::string replay_note;  ///< replay: where and why a cut-off recording stopped ("" when whole)
  int record_write_errors = 0;  ///< recording: pairs lost to write errors
  int record_dropped = 0;       ///< recording: pairs the writer had no room for
};

/// Runs until the source ends (then retracts home), max_duration_s passes or *stop is set.
/// Throws ConfigError / DeviceError / IoError for setup problems (nothing has moved then).
RunResult run_feeding(const RunOptions& options);

}  // namespace mealassist::app
