// mealassist run: the feeding system end to end (cameras or the synthetic scene -> vision ->
// stereo -> controller -> arm -> servo bus).
#include <atomic>
#include <csignal>
#include <fstream>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "mealassist/app/feeding_run.hpp"
#include "mealassist/common/args.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/control/controller.hpp"
#include "mealassist/io/scene.hpp"
#include "mealassist/web/dashboard.hpp"

namespace mealassist::app {

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }

const char* kHelp =
    "usage: mealassist run [--config FILE] [--scene SCRIPT | --left SRC --right SRC]\n"
    "                      [--servo PORT|sim] [--fast] [--duration S] [--out DIR]\n"
    "                      [--summary FILE] [--no-video] [--ui [ADDR:PORT]] [--ui-token TOKEN]\n"
    "                      [--record DIR] [--report FILE]\n"
    "       mealassist run --list-scenes | --print-config | --print-states\n"
    "\n"
    "Runs the feeding loop: both images -> face, nostrils, mouth -> 3D mouth -> controller ->\n"
    "arm -> servos. With no arguments: the built-in synthetic scene `meal` (a person eating\n"
    "four bites, about a minute) and the simulated servo board on a pseudo-terminal.\n"
    "\n"
    "  --config FILE     TOML configuration (docs/configuration.md; --print-config shows all "
    "keys)\n"
    "  --scene SCRIPT    a built-in scene (--list-scenes) or a .scene file\n"
    "  --left/--right    two cameras (/dev/videoN or N), two video files or two image folders\n"
    "  --servo PORT      serial port of the USB-ICS adapter / RCB-4 board, or sim\n"
    "  --fast            run the scene or files on simulated time, as fast as possible\n"
    "  --duration S      stop after S seconds of run time (then retract home)\n"
    "  --out DIR         summary.json, events.jsonl and run.avi go here (out/run)\n"
    "  --summary FILE    the JSON summary here instead\n"
    "  --no-video        do not write the annotated video\n"
    "  --ui [ADDR:PORT]  the caregiver's dashboard in a browser (default 127.0.0.1:8080; port 0:\n"
    "                    any free port); the URL and the control token are printed at start\n"
    "  --ui-token TOKEN  the control token (8..128 of A-Z a-z 0-9 . _ ~ -) instead of a random "
    "one\n"
    "  --record DIR      record both camera streams (PNG pairs), timestamps, configuration,\n"
    "                    calibration and the event log into DIR for `mealassist replay`\n"
    "  --report FILE     write an HTML report (plots, state timeline, latency, safety events)\n"
    "Ctrl-C (SIGINT / SIGTERM) retracts the arm home, then ends the run.\n";

}  // namespace

int cmd_run(const Argv& argv_in) {
  // --ui takes an optional value: alone (or before another option) it is the default address.
  Argv argv;
  for (std::size_t i = 0; i < argv_in.size(); ++i) {
    argv.push_back(argv_in[i]);
    if (argv_in[i] == "--ui" && (i + 1 == argv_in.size() || argv_in[i + 1].rfind("-", 0) == 0))
      argv.push_back("");
  }
  const Args args(argv,
                  {"config", "scene", "left", "right", "servo", "duration", "out", "summary", "ui",
                   "ui-token", "record", "report"},
                  {"fast", "no-video", "list-scenes", "print-config", "print-states", "help"},
                  {{"-h", "--help"}});
  if (args.has("help")) {
    std::cout << kHelp;
    return 0;
  }
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  if (args.has("list-scenes")) {
    for (const std::string& n : io::builtin_scene_script_names()) {
      const io::SceneScript s = io::builtin_scene_script(n);
      std::cout << n << "  (" << s.duration_s << " s)  " << s.name << "\n";
    }
    return 0;
  }
  if (args.has("print-states")) {
    std::cout << control::mermaid_diagram();
    return 0;
  }
  if (args.has("print-config")) {
    std::cout << default_config_toml();
    return 0;
  }
  RunOptions o;
  o.config = args.has("config") ? load_run_config(*args.get("config")) : default_run_config();
  RunConfig& c = o.config;
  if (args.has("scene") && (args.has("left") || args.has("right")))
    throw UsageError("give either --scene or --left/--right, not both");
  if (args.has("left") != args.has("right")) throw UsageError("--left and --right go together");
  if (auto s = args.get("scene")) {
    c.scene = *s;
    c.left.clear();
    c.right.clear();
  }
  if (args.has("left")) {
    c.left = *args.get("left");
    c.right = *args.get("right");
  }
  if (auto p = args.get("servo")) c.port = *p;
  if (args.has("fast")) c.realtime = false;
  if (args.has("no-video")) c.video = false;
  if (auto d = args.get("out")) c.out_dir = *d;
  o.max_duration_s = args.get_double("duration", 0.0);
  if (o.max_duration_s < 0) throw UsageError("--duration must be positive");
  o.summary_path = args.get_or("summary", "");
  o.record_dir = args.get_or("record", "");
  o.report_path = args.get_or("report", "");
  validate(c);
  if (args.has("ui-token") && !args.has("ui")) throw UsageError("--ui-token goes with --ui");
  std::unique_ptr<web::Dashboard> dashboard;
  if (args.has("ui")) {
    web::DashboardOptions d;
    d.listen = web::parse_listen_address(*args.get("ui"));
    d.token = args.get_or("ui-token", "");
    if (!d.token.empty()) web::check_token(d.token);
    d.config = c;
    dashboard = std::make_unique<web::Dashboard>(d);
    std::cout << "dashboard: " << dashboard->url() << "?token=" << dashboard->token() << "\n"
              << "dashboard: control token " << dashboard->token() << std::endl;
    if (!web::is_loopback(d.listen.host))
      std::cerr << "mealassist run: the dashboard listens on " << d.listen.host
                << ": anyone on that network can watch (controls need the token)\n";
    o.view = dashboard.get();
  }

  g_stop = false;
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  // A file-size limit is a write error to report (recording, event log), not the end of the run.
  signal(SIGXFSZ, SIG_IGN);
  o.stop = &g_stop;
  const RunResult r = run_feeding(o);
  signal(SIGINT, SIG_DFL);
  signal(SIGTERM, SIG_DFL);
  if (!r.report_path.empty()) std::cout << "mealassist run: report " << r.report_path << "\n";
  if (r.commands_outside_limits > 0) {
    std::cerr << "mealassist run: " << r.commands_outside_limits
              << " servo commands left the safe range: this is a defect, report it\n";
    return 1;
  }
  return 0;
}

}  // namespace mealassist::app
