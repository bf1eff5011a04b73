// mealassist servo: talk to the KONDO servos (ICS 3.5 through a USB-ICS adapter, or the
// RCB-4HV board) or to the simulated board, through the real driver.
#include <chrono>
#include <iostream>
#include <memory>
#include <optional>
#include <thread>

#include "commands.hpp"
#include "mealassist/arm/arm.hpp"
#include "mealassist/common/args.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/servo/ics.hpp"
#include "mealassist/servo/servo_bus.hpp"
#include "mealassist/servo/sim_board.hpp"

namespace mealassist::app {
namespace {

using namespace mealassist::servo;

const char* kHelp = R"(usage: mealassist servo --port DEV|sim --protocol ics|rcb4 [options] ACTION

actions:
  ping               is each servo (ICS) / the board and each servo slot (RCB-4) answering?
  move --id N --pos COUNT
                     command ONE servo to COUNT (must lie in the safe range); one count is
                     never sent to several joints
  home               command the servos to 7500 (the power-on pose)
  free               torque off (ICS reports the position)
  hold               hold where they are now (ICS 3.5: free, then hold at the reported position)
  read               current position in counts; never moves a servo (ICS: the ICS 3.6 read
                     A0|id 05; an ICS 3.5 servo does not answer it: exit 1, use `free`, which
                     reports the position)
  id                 ICS only: read the ID of the ONE servo on the bus
  set-id --to N      ICS only: give the ONE servo on the bus the ID N (0..31)

options:
  --port DEV|sim     serial device (e.g. /dev/ttyUSB0, /dev/kondo) or `sim`: a simulated board
                     on a pseudo-terminal, driven through the real driver
  --protocol P       ics (servos on a USB-ICS adapter, default) or rcb4 (RCB-4HV board)
  --baud N           115200 (default), 625000 or 1250000
  --id N             one servo; --ids 1,2,3 several (default 1,2,3: shoulder, elbow, wrist)
  --safe-min N       lowest count ever sent (default 4000, the arm's); --safe-max N highest (default
                     11000); both must lie inside the ICS travel 3500..11500
  --timeout-ms N     reply timeout per attempt (default 100); --retries N extra attempts (default 2)
  --speed N          servo speed parameter 1..127 before a move (written to the servo's EEPROM)
  --sio 1|2          RCB-4: servos on SIO1-4 (default) or SIO5-8; --frames N RCB-4 move frames (default 2)
  --wait             after move/home, poll the position until it is within 10 counts (up to 3 s);
                     an ICS 3.5 servo is polled by re-sending the target it was just sent
  --dry-run          print the frames that would be sent, in hex, one per line; open no port
  --verbose          log every frame sent and received on stderr
  --sim-fault K[@ID] with --port sim (not --dry-run): inject silence|checksum|garbage|late|dead
                     (dead needs @ID; ID 0..31)

exit: 0 ok, 1 a servo or port failed (message on stderr), 2 bad usage.
)";

int parse_count(const std::string& flag, const std::string& text) {
  std::size_t used = 0;
  int v = 0;
  try {
    v = std::stoi(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || text.empty())
    throw UsageError("option " + flag + " needs a whole number, got '" + text + "'");
  return v;
}

std::vector<int> parse_ids(const std::string& text) {
  // Every comma separates two whole numbers: no empty item, no leading/trailing comma.
  std::vector<int> ids;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    const std::string item =
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (item.empty())
      throw UsageError("option --ids needs a list like 1,2,3 (no empty item), got '" + text + "'");
    const int id = parse_count("--ids", item);
    for (int seen : ids)
      if (seen == id)
        throw UsageError("option --ids names servo " + item + " twice, got '" + text + "'");
    ids.push_back(id);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return ids;
}

/// --sim-fault K[@ID], checked before anything is planned or opened: a usage error unless
/// with --port sim (and no --dry-run, which simulates nothing), for an unknown kind, and for a
/// servo ID outside 0..31.
std::optional<SimFault> sim_fault_option(const Args& args) {
  const auto f = args.get("sim-fault");
  if (!f) return std::nullopt;
  if (args.get_or("port", "") != "sim")
    throw UsageError(
        "--sim-fault injects a fault into the simulated board: it only goes with --port sim");
  if (args.has("dry-run"))
    throw UsageError("--sim-fault does nothing with --dry-run (no board is simulated)");
  const auto at = f->find('@');
  const auto kind = parse_sim_fault(f->substr(0, at));
  if (!kind || *kind == SimFaultKind::kNone)
    throw UsageError("--sim-fault must be silence, checksum, garbage, late or dead@ID, got '" + *f +
                     "'");
  SimFault fault{*kind};
  if (at != std::string::npos) {
    fault.servo_id = parse_count("--sim-fault", f->substr(at + 1));
    if (fault.servo_id < 0 || fault.servo_id > ics::kMaxId)
      throw UsageError("--sim-fault " + *f + ": the servo ID must be 0..31");
  }
  if (*kind == SimFaultKind::kDeadServo && fault.servo_id < 0)
    throw UsageError("--sim-fault dead needs the servo, e.g. dead@2");
  return fault;
}

/// A port for --dry-run: never opened, fails loudly if anything tries to use it.
struct NoPort final : SerialPort {
  std::string n = "(dry run)";
  void write(const Bytes&) override { throw DeviceError("dry run: no port is open"); }
  Bytes read(std::size_t, std::chrono::microseconds) override {
    throw DeviceError("dry run: no port is open");
  }
  void flush_input() override {}
  const std::string& name() const override { return n; }
};

// The bus operation of the action named on the command line.
BusOp action_op(const std::string& action) {
  if (action == "ping") return BusOp::kPing;
  if (action == "move" || action == "home") return BusOp::kMove;
  if (action == "free") return BusOp::kFree;
  if (action == "hold") return BusOp::kHold;
  if (action == "read") return BusOp::kRead;
  if (action == "id") return BusOp::kReadId;
  if (action == "set-id") return BusOp::kWriteId;
  throw UsageError("unknown action '" + action + "' (" + kServoActions + ")");
}

// The link of the options: protocol, baud, servo IDs, safe range, reply timeout, retries and
// the RCB-4's SIO and frames, validated (a UsageError names the option at fault).
BusConfig bus_config(const Args& args) {
  BusConfig cfg;
  const auto protocol = parse_protocol(args.get_or("protocol", "ics"));
  if (!protocol)
    throw UsageError("--protocol must be ics or rcb4, got '" + args.get_or("protocol", "") + "'");
  cfg.protocol = *protocol;
  cfg.baud = args.get_int("baud", 115200);
  if (!is_supported_baud(cfg.protocol, cfg.baud))
    throw UsageError("--baud must be " + supported_bauds_text(cfg.protocol) + " for --protocol " +
                     std::string(to_string(cfg.protocol)) + ", got " + std::to_string(cfg.baud));
  if (args.get("id") && args.get("ids")) throw UsageError("give --id or --ids, not both");
  if (auto id = args.get("id")) cfg.ids = {parse_count("--id", *id)};
  if (auto ids = args.get("ids")) cfg.ids = parse_ids(*ids);
  cfg.safe.min_counts = args.get_int("safe-min", cfg.safe.min_counts);
  cfg.safe.max_counts = args.get_int("safe-max", cfg.safe.max_counts);
  const int timeout_ms = args.get_int("timeout-ms", 100);
  if (timeout_ms < 1 || timeout_ms > 10000) throw UsageError("--timeout-ms must be 1..10000");
  cfg.reply_timeout = std::chrono::milliseconds(timeout_ms);
  cfg.retries = args.get_int("retries", cfg.retries);
  cfg.rcb4_sio = args.get_int("sio", cfg.rcb4_sio);
  cfg.rcb4_speed_frames = args.get_int("frames", cfg.rcb4_speed_frames);
  try {
    cfg.validate();
  } catch (const ConfigError& e) {
    throw UsageError(e.what());
  }
  return cfg;
}

// --speed N (1..127): the speed parameter written to each servo before the action; none
// without the option.
std::optional<int> speed_option(const Args& args) {
  const int speed_value = args.get_int("speed", 0);
  if (args.get("speed") && (speed_value < 1 || speed_value > 127))
    throw UsageError("--speed must be 1..127");
  if (!args.get("speed")) return std::nullopt;
  return speed_value;
}

// The servos the action addresses and their counts (move: --id and --pos; home: every servo to
// the power-on pose; id / set-id: the only servo on the bus, set-id's --to also in cfg.ids),
// after the checks of the options that go with the action.
std::vector<ServoTarget> action_targets(const Args& args, const std::string& action, BusOp op,
                                        BusConfig& cfg) {
  int target = 0;
  if (action == "move") {
    // One count is one servo's position: the joints' counts differ, so never broadcast it.
    if (!args.get("id"))
      throw UsageError("move drives one servo: give --id N (not --ids); use `home` for all joints");
    if (!args.get("pos")) throw UsageError("move needs --pos COUNT");
    target = parse_count("--pos", *args.get("pos"));
  } else if (args.get("pos")) {
    throw UsageError("--pos only goes with move");
  } else if (action == "home") {
    target = kHomeCounts;
  }
  std::vector<ServoTarget> targets;
  for (int id : cfg.ids) targets.push_back({id, target});
  if (op == BusOp::kReadId || op == BusOp::kWriteId) {
    if (cfg.protocol != Protocol::kIcs)
      throw UsageError(action + " is an ICS command (--protocol ics)");
    if (args.get("id") || args.get("ids"))
      throw UsageError(action + " talks to the only servo on the bus: no --id");
    if (op == BusOp::kWriteId) {
      if (!args.get("to")) throw UsageError("set-id needs --to N");
      const int to = parse_count("--to", *args.get("to"));
      if (to < 0 || to > ics::kMaxId) throw UsageError("--to must be 0..31");
      targets = {{to, 0}};
      cfg.ids = {to};
    } else {
      targets = {{0, 0}};
    }
  } else if (args.get("to")) {
    throw UsageError("--to only goes with set-id");
  }
  return targets;
}

// --dry-run: the frames the action would send, in hex on stdout, one per line.
void print_dry_run(const BusConfig& cfg, BusOp op, const std::vector<ServoTarget>& targets,
                   std::optional<int> speed) {
  NoPort none;
  auto bus = make_bus(none, cfg);
  if (speed)
    for (const auto& t : targets) {
      const ServoTarget s{t.id, *speed};
      for (const Bytes& f : bus->plan(BusOp::kSetSpeed, std::span(&s, 1)))
        std::cout << to_hex(f) << "\n";
    }
  for (const Bytes& f : bus->plan(op, targets)) std::cout << to_hex(f) << "\n";
  if (op == BusOp::kHold)
    std::cerr
        << "(dry run: hold then sends the position the servo reports; it cannot be known here)\n";
}

// --port sim: the simulated board for the link (id / set-id: one factory-fresh servo), with
// the --sim-fault injected.
std::unique_ptr<SimBoard> start_sim(const BusConfig& cfg, BusOp op,
                                    const std::optional<SimFault>& sim_fault) {
  SimConfig sc;
  sc.protocol = cfg.protocol;
  sc.baud = cfg.baud;
  sc.ids = cfg.ids;
  if (op == BusOp::kReadId || op == BusOp::kWriteId) sc.ids = {0};  // one factory-fresh servo
  sc.rcb4_sio = cfg.rcb4_sio;
  auto sim = std::make_unique<SimBoard>(sc);
  if (sim_fault) sim->inject(*sim_fault);
  std::cerr << "simulated " << (cfg.protocol == Protocol::kIcs ? "ICS servos" : "RCB-4 board")
            << " on " << sim->port_path() << "\n";
  return sim;
}

// Each servo's answer on stdout ("servo ID: what"), each failure on stderr (once for a packet
// that failed for several servos), and the count of failures.
struct ServoReport {
  explicit ServoReport(BusOp action) : op(action) {}

  BusOp op;
  int failures = 0;
  std::string last_error;

  void operator()(int id, const BusResult& r, const std::string& what) {
    if (!r.ok()) {
      ++failures;
      if (r.detail != last_error)
        std::cerr << "mealassist servo: " << r.detail << "\n";  // once per packet
      last_error = r.detail;
      return;
    }
    std::cout << "servo " << id << ": " << what;
    if (r.position_counts)
      std::cout << (op == BusOp::kMove ? " (was at " : " (at ") << *r.position_counts << " counts)";
    std::cout << "\n";
  }
};

// The action on the bus, each result reported.
void run_action(ServoBus& bus, BusOp op, const BusConfig& cfg,
                const std::vector<ServoTarget>& targets, ServoReport& report) {
  switch (op) {
    case BusOp::kPing:
      for (int id : cfg.ids) report(id, bus.ping(id), "answers");
      break;
    case BusOp::kMove: {
      auto results = bus.move_many(targets);
      for (std::size_t i = 0; i < results.size(); ++i)
        report(targets[i].id, results[i],
               "moving to " + std::to_string(targets[i].counts) + " counts");
      break;
    }
    case BusOp::kFree:
      for (int id : cfg.ids) report(id, bus.free(id), "free");
      break;
    case BusOp::kHold:
      for (int id : cfg.ids) report(id, bus.hold(id), "holding");
      break;
    case BusOp::kRead:  // read-only: never re-sends a move (see IcsBus::read_position)
      for (int id : cfg.ids) {
        auto r = bus.read_position(id);
        if (r.ok())
          std::cout << "servo " << id << ": " << *r.position_counts << " counts\n";
        else
          report(id, r, "");
      }
      break;
    case BusOp::kReadId:
    case BusOp::kWriteId: {
      auto& ics_bus = dynamic_cast<IcsBus&>(bus);
      auto r = op == BusOp::kReadId ? ics_bus.read_id() : ics_bus.write_id(targets[0].id);
      if (r.ok())
        std::cout << "servo ID " << *r.value << (op == BusOp::kWriteId ? " set\n" : "\n");
      else
        report(0, r, "");
      break;
    }
    default:
      break;
  }
}

// --wait: polls each target's position until it is within 10 counts, up to 3 s in all.
void wait_for_targets(ServoBus& bus, const std::vector<ServoTarget>& targets,
                      const std::string& device, ServoReport& report) {
  const auto t0 = std::chrono::steady_clock::now();
  for (const auto& t : targets) {
    std::optional<int> at;
    while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(3)) {
      // ICS 3.5 servos report the position only in reply to a command: re-send the target
      // this process has just sent (documented in the help under --wait).
      auto* ics_bus = dynamic_cast<IcsBus*>(&bus);
      auto r = ics_bus ? ics_bus->read_position_resending_move(t.id) : bus.read_position(t.id);
      if (!r.ok()) {
        report(t.id, r, "");
        break;
      }
      at = r.position_counts;
      if (std::abs(*at - t.counts) <= 10) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (at && std::abs(*at - t.counts) <= 10) {
      std::cout << "servo " << t.id << ": at " << *at << " counts after "
                << static_cast<int>(s * 1000) << " ms\n";
    } else if (at) {
      ++report.failures;
      std::cerr << "mealassist servo: servo " << t.id << " on " << device << " is at " << *at
                << " counts, not " << t.counts << ", after 3 s\n";
    }
  }
}

}  // namespace

int cmd_servo(const Argv& argv) {
  Args args(argv,
            {"port", "protocol", "baud", "id", "ids", "pos", "timeout-ms", "retries", "safe-min",
             "safe-max", "speed", "sio", "frames", "sim-fault", "to"},
            {"dry-run", "verbose", "wait", "help"}, {{"-h", "--help"}});
  if (args.has("help")) {
    std::cout << kHelp;
    return 0;
  }
  if (args.positional().size() != 1)
    throw UsageError(std::string("give exactly one action: ") + kServoActions);
  const std::string action = args.positional()[0];
  const BusOp op = action_op(action);
  BusConfig cfg = bus_config(args);
  const std::optional<int> speed = speed_option(args);
  const std::vector<ServoTarget> targets = action_targets(args, action, op, cfg);
  // Refuse an unsafe target before any port is opened or any simulator started.
  if (op == BusOp::kMove)
    for (const auto& t : targets) {
      std::string why;
      if (check_target(cfg, t.id, t.counts, &why) != Fault::kNone) {
        std::cerr << "mealassist servo: " << why << "\n";
        return 1;
      }
    }

  const std::string port_name = args.get_or("port", "");
  const std::optional<SimFault> sim_fault = sim_fault_option(args);
  if (args.has("dry-run")) {
    print_dry_run(cfg, op, targets, speed);
    return 0;
  }
  if (port_name.empty()) throw UsageError("give --port DEV (e.g. /dev/ttyUSB0) or --port sim");

  std::unique_ptr<SimBoard> sim;
  std::string device = port_name;
  if (port_name == "sim") {
    sim = start_sim(cfg, op, sim_fault);
    device = sim->port_path();
  }
  TermiosSerialPort port(device, cfg.baud);
  auto bus = make_bus(port, cfg);
  if (args.has("verbose"))
    bus->set_logger([](const CommandRecord& r) { std::cerr << describe(r) << "\n"; });

  ServoReport report(op);
  if (speed)
    for (int id : cfg.ids) {
      auto r = bus->set_speed(id, *speed);
      if (!r.ok()) report(id, r, "");
    }
  if (report.failures) return 1;
  run_action(*bus, op, cfg, targets, report);
  if (!report.failures && op == BusOp::kMove && args.has("wait"))
    wait_for_targets(*bus, targets, device, report);
  return report.failures ? 1 : 0;
}

}  // namespace mealassist::app
