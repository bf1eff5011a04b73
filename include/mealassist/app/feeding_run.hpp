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

#include "mealassist/app/run_config.hpp"
#include "mealassist/app/run_view.hpp"

namespace mealassist::app {

struct RunOptions {
  RunConfig config = default_run_config();
  std::string summary_path;        ///< JSON summary (default: out_dir/summary.json)
  bool status_line = true;         ///< live status line on stderr when it is a terminal
  double max_duration_s = 0.0;     ///< stop after this much run time (0: the source's end)
  const std::atomic<bool>* stop = nullptr;  ///< set by SIGINT / SIGTERM: retract, then end
  RunView* view = nullptr;         ///< a viewer (dashboard): snapshots out, commands in
};

/// What the run ended with (the summary has the details).
struct RunResult {
  int bites = 0;
  int safety_events = 0;
  int commands_outside_limits = 0;  ///< servo frames whose positions left the safe range (must be 0)
  bool ended_stopped = false;       ///< the run ended in the stopped state (e-stop / servo fault)
  std::string summary_path;
};

/// Runs until the source ends (then retracts home), max_duration_s passes or *stop is set.
/// Throws ConfigError / DeviceError / IoError for setup problems (nothing has moved then).
RunResult run_feeding(const RunOptions& options);

}  // namespace mealassist::app
