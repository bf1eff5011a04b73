// The feeding controller (SPEC 7): derive triggers from the input, pick the highest-priority
// one that has a row in the transition table for the current state, apply that row. See
// docs/controller.md.
#include "mealassist/control/controller.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "mealassist/common/error.hpp"

namespace mealassist::control {
namespace {

using S = State;
using T = Trigger;
using O = Outcome;

// ---------------------------------------------------------------------------------------------
// The transition table (data). One row per (from, trigger); build_index() rejects duplicates
// at compile time.
constexpr auto kTable = std::to_array<Transition>({
    // home: feeding off, arm at (or arriving at) home.
    {S::home, T::cmd_estop, S::stopped, O::hold},
    {S::home, T::servo_fault, S::stopped, O::hold},
    {S::home, T::cmd_start, S::waiting, O::none},
    // waiting: at home, feeding on.
    {S::waiting, T::cmd_estop, S::stopped, O::hold},
    {S::waiting, T::servo_fault, S::stopped, O::hold},
    {S::waiting, T::out_of_plane, S::waiting, O::stay},
    {S::waiting, T::unreachable, S::waiting, O::stay},
    {S::waiting, T::mouth_open_confirmed, S::approaching, O::approach},
    {S::waiting, T::cmd_pause, S::home, O::none},
    {S::waiting, T::cmd_bite_now, S::approaching, O::approach},
    {S::waiting, T::cmd_home, S::home, O::none},
    // approaching the stand-off point.
    {S::approaching, T::cmd_estop, S::stopped, O::hold},
    {S::approaching, T::servo_fault, S::stopped, O::hold},
    {S::approaching, T::camera_stale, S::retracting, O::retract},
    {S::approaching, T::face_lost, S::retracting, O::retract},
    {S::approaching, T::head_down, S::retracting, O::retract},
    {S::approaching, T::out_of_plane, S::retracting, O::retract},
    {S::approaching, T::head_moved, S::approaching, O::back_to_standoff},
    {S::approaching, T::mouth_drifted, S::approaching, O::back_to_standoff},
    {S::approaching, T::unreachable, S::retracting, O::retract},
    {S::approaching, T::mouth_closed_confirmed, S::retracting, O::retract},
    {S::approaching, T::arrived, S::pausing, O::none},
    {S::approaching, T::cmd_pause, S::retracting, O::retract},
    {S::approaching, T::cmd_home, S::retracting, O::retract},
    // pausing at the stand-off point.
    {S::pausing, T::cmd_estop, S::stopped, O::hold},
    {S::pausing, T::servo_fault, S::stopped, O::hold},
    {S::pausing, T::camera_stale, S::retracting, O::retract},
    {S::pausing, T::face_lost, S::retracting, O::retract},
    {S::pausing, T::head_down, S::retracting, O::retract},
    {S::pausing, T::out_of_plane, S::retracting, O::retract},
    {S::pausing, T::head_moved, S::approaching, O::back_to_standoff},
    {S::pausing, T::mouth_drifted, S::pausing, O::back_to_standoff},
    {S::pausing, T::unreachable, S::retracting, O::retract},
    {S::pausing, T::mouth_closed_confirmed, S::retracting, O::retract},
    {S::pausing, T::pause_elapsed, S::entering, O::enter},
    {S::pausing, T::cmd_pause, S::retracting, O::retract},
    {S::pausing, T::cmd_home, S::retracting, O::retract},
    // entering: stand-off point -> entry point.
    {S::entering, T::cmd_estop, S::stopped, O::hold},
    {S::entering, T::servo_fault, S::stopped, O::hold},
    {S::entering, T::camera_stale, S::retracting, O::retract},
    {S::entering, T::face_lost, S::retracting, O::retract},
    {S::entering, T::head_down, S::retracting, O::retract},
    {S::entering, T::out_of_plane, S::retracting, O::retract},
    {S::entering, T::head_moved, S::retracting, O::retract},
    {S::entering, T::unreachable, S::retracting, O::retract},
    {S::entering, T::mouth_closed_confirmed, S::retracting, O::retract},
    {S::entering, T::arrived, S::in_mouth, O::none},
    {S::entering, T::cmd_pause, S::retracting, O::retract},
    {S::entering, T::cmd_home, S::retracting, O::retract},
    // in_mouth: at the entry point until the lips close.
    {S::in_mouth, T::cmd_estop, S::stopped, O::hold},
    {S::in_mouth, T::servo_fault, S::stopped, O::hold},
    {S::in_mouth, T::camera_stale, S::retracting, O::retract},
    {S::in_mouth, T::face_lost, S::retracting, O::retract},
    {S::in_mouth, T::head_down, S::retracting, O::retract},
    {S::in_mouth, T::out_of_plane, S::retracting, O::retract},
    {S::in_mouth, T::head_moved, S::retracting, O::retract},
    {S::in_mouth, T::mouth_closed_confirmed, S::retracting, O::retract},
    {S::in_mouth, T::cmd_pause, S::retracting, O::retract},
    {S::in_mouth, T::cmd_home, S::retracting, O::retract},
    // retracting: withdraw to the stand-off point when past it, then home.
    {S::retracting, T::cmd_estop, S::stopped, O::hold},
    {S::retracting, T::servo_fault, S::stopped, O::hold},
    {S::retracting, T::unreachable, S::stopped, O::hold},
    {S::retracting, T::withdrawn, S::retracting, O::retract},
    {S::retracting, T::arrived, S::waiting, O::none},
    {S::retracting, T::arrived_idle, S::home, O::none},
    {S::retracting, T::cmd_start, S::retracting, O::none},
    {S::retracting, T::cmd_pause, S::retracting, O::none},
    {S::retracting, T::cmd_home, S::retracting, O::none},
    // stopped: only a release does anything.
    {S::stopped, T::cmd_release, S::retracting, O::retract},
});

constexpr std::size_t at(State s) { return static_cast<std::size_t>(s); }
constexpr std::size_t at(Trigger t) { return static_cast<std::size_t>(t); }

using RowIndex = std::array<std::array<std::int16_t, kTriggerCount>, kStateCount>;

constexpr RowIndex build_index() {
  RowIndex index{};
  for (auto& row : index) row.fill(-1);
  for (std::size_t i = 0; i < kTable.size(); ++i) {
    std::int16_t& slot = index[at(kTable[i].from)][at(kTable[i].trigger)];
    if (slot != -1) throw "duplicate (state, trigger) row in the transition table";
    slot = static_cast<std::int16_t>(i);
  }
  return index;
}
constexpr RowIndex kIndex = build_index();
static_assert(at(T::mouth_drifted) + 1 == kTriggerCount, "kTriggerCount = the number of triggers");
static_assert(at(S::stopped) + 1 == kStateCount, "kStateCount = the number of states");

const Transition* find_row(State s, Trigger t) {
  const std::int16_t i = kIndex[at(s)][at(t)];
  return i < 0 ? nullptr : &kTable[static_cast<std::size_t>(i)];
}

// Trigger priority, highest first (one trigger acts per step).
constexpr std::array kPriority = {
    T::cmd_estop,
    T::cmd_release,
    T::servo_fault,
    T::camera_stale,
    T::face_lost,
    T::head_down,
    T::out_of_plane,
    T::head_moved,
    T::mouth_drifted,
    T::unreachable,
    T::mouth_closed_confirmed,
    T::arrived,
    T::withdrawn,
    T::arrived_idle,
    T::pause_elapsed,
    T::mouth_open_confirmed,
    T::cmd_start,
    T::cmd_pause,
    T::cmd_bite_now,
    T::cmd_home,
};

using TriggerSet = std::uint32_t;
static_assert(kTriggerCount <= 32);
constexpr TriggerSet bit(Trigger t) { return TriggerSet{1} << at(t); }

Trigger command_trigger(Command c) {
  switch (c) {
    case Command::start:
      return T::cmd_start;
    case Command::pause:
      return T::cmd_pause;
    case Command::bite_now:
      return T::cmd_bite_now;
    case Command::go_home:
      return T::cmd_home;
    case Command::estop:
      return T::cmd_estop;
    case Command::release:
      return T::cmd_release;
    case Command::none:
      break;
  }
  return T::none;
}

bool moving(State s) {
  return s == S::approaching || s == S::pausing || s == S::entering || s == S::in_mouth;
}

bool finite(const CameraPointMm& p) {
  return std::isfinite(p.x_mm) && std::isfinite(p.y_mm) && std::isfinite(p.z_mm);
}

double distance_mm(const CameraPointMm& a, const CameraPointMm& b) {
  return std::hypot(a.x_mm - b.x_mm, a.y_mm - b.y_mm, a.z_mm - b.z_mm);
}

// ---------------------------------------------------------------------------------------------
// Config validation.

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

[[noreturn]] void fail(const std::string& field, double v, const std::string& rule) {
  throw ConfigError("controller." + field + " = " + num(v) + ": " + rule);
}

void check_range(const char* field, double v, double lo, double hi, const char* unit) {
  if (!(v >= lo && v <= hi)) {
    fail(field, v, "must be in " + num(lo) + ".." + num(hi) + (*unit ? " " : "") + unit);
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Names.

std::string_view to_string(State s) {
  static constexpr std::array<std::string_view, kStateCount> kNames = {
      "home", "waiting", "approaching", "pausing", "entering", "in_mouth", "retracting", "stopped"};
  return at(s) < kNames.size() ? kNames[at(s)] : "unknown";
}

std::string_view to_string(Command c) {
  static constexpr std::array<std::string_view, 7> kNames = {
      "none", "start", "pause", "bite_now", "go_home", "estop", "release"};
  const auto i = static_cast<std::size_t>(c);
  return i < kNames.size() ? kNames[i] : "unknown";
}

std::string_view to_string(MotionKind k) {
  static constexpr std::array<std::string_view, 6> kNames = {"none",     "hold",  "home",
                                                             "standoff", "enter", "withdraw"};
  const auto i = static_cast<std::size_t>(k);
  return i < kNames.size() ? kNames[i] : "unknown";
}

std::string_view to_string(Trigger t) {
  static constexpr std::array<std::string_view, kTriggerCount> kNames = {"none",
                                                                         "cmd_start",
                                                                         "cmd_pause",
                                                                         "cmd_bite_now",
                                                                         "cmd_home",
                                                                         "cmd_estop",
                                                                         "cmd_release",
                                                                         "mouth_open_confirmed",
                                                                         "mouth_closed_confirmed",
                                                                         "arrived",
                                                                         "pause_elapsed",
                                                                         "face_lost",
                                                                         "head_down",
                                                                         "head_moved",
                                                                         "camera_stale",
                                                                         "servo_fault",
                                                                         "out_of_plane",
                                                                         "unreachable",
                                                                         "withdrawn",
                                                                         "arrived_idle",
                                                                         "mouth_drifted"};
  return at(t) < kNames.size() ? kNames[at(t)] : "unknown";
}

std::string_view to_string(Outcome o) {
  static constexpr std::array<std::string_view, 7> kNames = {
      "none", "approach", "enter", "retract", "back_to_standoff", "hold", "stay"};
  const auto i = static_cast<std::size_t>(o);
  return i < kNames.size() ? kNames[i] : "unknown";
}

std::span<const Transition> transition_table() { return kTable; }

std::string mermaid_diagram() {
  std::string out = "stateDiagram-v2\n    [*] --> home\n";
  for (const Transition& r : kTable) {
    out += "    ";
    out += to_string(r.from);
    out += " --> ";
    out += to_string(r.to);
    out += " : ";
    out += to_string(r.trigger);
    if (r.outcome != O::none) {
      out += " / ";
      out += to_string(r.outcome);
    }
    out += '\n';
  }
  return out;
}

void ControllerConfig::validate() const {
  check_range("confirm_frames", confirm_frames, 1, 30, "frames");
  check_range("face_lost_frames", face_lost_frames, 1, 30, "frames");
  check_range("head_down_frames", head_down_frames, 1, 30, "frames");
  check_range("stale_frame_s", stale_frame_s, 0.02, 2.0, "s");
  check_range("open_on", open_on, 0.0, 1.0, "");
  check_range("open_off", open_off, 0.0, 1.0, "");
  if (!(open_off < open_on))
    fail("open_off", open_off, "must be below controller.open_on = " + num(open_on));
  check_range("baseline_s", baseline_s, 0.0, 30.0, "s");
  check_range("baseline_min_span", baseline_min_span, 0.0, 1.0, "");
  check_range("baseline_on_frac", baseline_on_frac, 0.0, 1.0, "");
  check_range("baseline_off_frac", baseline_off_frac, 0.0, 1.0, "");
  if (!(baseline_off_frac < baseline_on_frac)) {
    fail("baseline_off_frac", baseline_off_frac,
         "must be below controller.baseline_on_frac = " + num(baseline_on_frac));
  }
  check_range("standoff_mm", standoff_mm, 10.0, 150.0, "mm");
  check_range("entry_depth_mm", entry_depth_mm, 0.0, kMaxEntryDepthMm, "mm");
  check_range("pause_s", pause_s, 0.0, 10.0, "s");
  check_range("approach_speed_mm_s", approach_speed_mm_s, 10.0, 400.0, "mm/s");
  check_range("entry_speed_mm_s", entry_speed_mm_s, 5.0, 100.0, "mm/s");
  if (!(entry_speed_mm_s <= approach_speed_mm_s)) {
    fail("entry_speed_mm_s", entry_speed_mm_s,
         "must be at most controller.approach_speed_mm_s = " + num(approach_speed_mm_s));
  }
  check_range("head_move_limit_mm", head_move_limit_mm, 5.0, 200.0, "mm");
  check_range("track_mm", track_mm, 0.0, 50.0, "mm");
  if (!(track_mm < head_move_limit_mm))
    fail("track_mm", track_mm, "must be below controller.head_move_limit_mm");
  check_range("release_speed_mm_s", release_speed_mm_s, 5.0, 400.0, "mm/s");
}

// ---------------------------------------------------------------------------------------------
// The controller's step helpers (a nested struct, so they see the private state).

struct Controller::Impl {
  struct Choice {
    const Transition* row = nullptr;
    Trigger trigger = T::none;
    arm::Refusal refusal = arm::Refusal::none;
  };

  static void push(Output& out, const Event& e) {
    // At most one event of each of the 4 kinds per step, so this never drops in practice.
    if (out.event_count < kMaxEventsPerStep) {
      out.events[static_cast<std::size_t>(out.event_count++)] = e;
    }
  }

  enum class Mouth : std::uint8_t { unknown, open, closed, between };

  // One frame's mouth against the thresholds in use (no face / NaN: unknown).
  static Mouth classify(const Controller& c, const Observation& f) {
    if (!f.face || !std::isfinite(f.opening)) return Mouth::unknown;
    if (c.state_ == S::in_mouth) {
      // With the spoon between the lips the opening reads higher than the person's closed
      // mouth: closing counts from halfway between the closed baseline and the opening the
      // mouth had while the spoon went in.
      const double half = c.baseline_.closed + 0.5 * (c.entry_opening_ - c.baseline_.closed);
      if (f.opening < std::max(c.baseline_.open_off, half)) return Mouth::closed;
    }
    if (f.opening > c.baseline_.open_on) return Mouth::open;
    if (f.opening < c.baseline_.open_off) return Mouth::closed;
    return Mouth::between;
  }

  static void observe(Controller& c, const Observation& f, double now) {
    const ControllerConfig& k = c.config_;
    c.frame_seen_ = true;
    c.last_frame_t_s_ = now;
    c.no_face_run_ = f.face ? 0 : std::min(c.no_face_run_ + 1, k.face_lost_frames);
    c.head_down_run_ = f.head_down ? std::min(c.head_down_run_ + 1, k.head_down_frames) : 0;
    c.mouth_known_ = f.face && f.mouth_valid && finite(f.mouth_cam_mm);
    if (c.mouth_known_) c.mouth_cam_mm_ = f.mouth_cam_mm;
    if (c.state_ == S::entering && f.face && std::isfinite(f.opening))
      c.entry_opening_ = std::max(c.entry_opening_, f.opening);
    if (c.state_ != S::entering && c.state_ != S::in_mouth) c.entry_opening_ = 0.0;
    const Mouth mouth = classify(c, f);
    c.open_run_ = mouth == Mouth::open ? std::min(c.open_run_ + 1, k.confirm_frames) : 0;
    c.closed_run_ = mouth == Mouth::closed ? std::min(c.closed_run_ + 1, k.confirm_frames) : 0;
    if (c.open_run_ >= k.confirm_frames) c.open_seen_ = true;
    if (c.learning() && f.face && std::isfinite(f.opening)) {
      if (!c.learn_started_) {
        c.learn_started_ = true;
        c.learn_since_s_ = now;
      }
      if (c.sample_count_ < kBaselineSamples) {
        c.samples_[static_cast<std::size_t>(c.sample_count_++)] = static_cast<float>(f.opening);
      }
    }
  }

  static double percentile(const Controller& c, double p) {
    const auto i = static_cast<std::size_t>(std::floor(p * (c.sample_count_ - 1)));
    return static_cast<double>(c.samples_[i]);
  }

  // Ends the learning: thresholds from the person's openings, or the fixed ones.
  static void finish_baseline(Controller& c, double now, Output& out) {
    const ControllerConfig& k = c.config_;
    Baseline b;
    b.open_on = k.open_on;
    b.open_off = k.open_off;
    if (c.sample_count_ > 0) {
      std::sort(c.samples_.begin(), c.samples_.begin() + c.sample_count_);
      b.closed = percentile(c, 0.2);
      b.open = percentile(c, 0.9);
      const double span = b.open - b.closed;
      if (span > 0.0 && span >= k.baseline_min_span) {
        b.learned = true;
        b.open_on = b.closed + k.baseline_on_frac * span;
        b.open_off = b.closed + k.baseline_off_frac * span;
      }
    }
    c.baseline_ = b;
    c.baseline_ready_ = true;
    c.sample_count_ = 0;
    c.open_run_ = 0;  // the thresholds changed: runs start over
    c.closed_run_ = 0;
    Event e;
    e.t_s = now;
    e.kind = EventKind::baseline_ready;
    e.from = e.to = c.state_;
    e.value1 = b.closed;
    e.value2 = b.open;
    push(out, e);
  }

  static void update_learning(Controller& c, double now, Output& out) {
    if (!c.learning() || !c.learn_started_) return;
    if (now - c.learn_since_s_ >= c.config_.baseline_s || c.sample_count_ == kBaselineSamples) {
      finish_baseline(c, now, out);
    }
  }

  static void begin_baseline(Controller& c, double now, Output& out) {
    if (c.baseline_ready_) return;
    c.sample_count_ = 0;
    c.learn_started_ = false;
    if (c.config_.baseline_s <= 0.0) finish_baseline(c, now, out);
  }

  // Triggers from the current mouth measurement, in a state where the spoon is out.
  static TriggerSet mouth_position_triggers(const Controller& c, const Input& in) {
    if (!moving(c.state_) || !in.has_frame || !c.mouth_known_) return 0;
    TriggerSet set = 0;
    const arm::ArmPointMm m = c.arm_.config().camera_to_arm.apply(c.mouth_cam_mm_);
    if (std::fabs(m.z_mm) > c.arm_.config().plane_tolerance_mm) set |= bit(T::out_of_plane);
    // head_moved: from where the mouth was when the bite (or its last re-aim after a head
    // movement) began; mouth_drifted: from the current aim, which follows small drifts.
    const double moved = distance_mm(c.mouth_cam_mm_, c.origin_cam_mm_);
    const double drifted = distance_mm(c.mouth_cam_mm_, c.aim_cam_mm_);
    if (moved > c.config_.head_move_limit_mm) {
      set |= bit(T::head_moved);
    } else if (c.config_.track_mm > 0.0 && drifted > c.config_.track_mm &&
               (c.state_ == S::approaching || c.state_ == S::pausing)) {
      set |= bit(T::mouth_drifted);
    }
    return set;
  }

  static TriggerSet motion_triggers(const Controller& c, const MotionStatus& m) {
    const MotionKind kind = c.goal_.kind;
    if (m.goal_id != c.goal_.id || kind == MotionKind::none || kind == MotionKind::hold) return 0;
    if (m.refused) return bit(T::unreachable);
    if (!m.arrived) return 0;
    if (kind == MotionKind::withdraw) return bit(T::withdrawn);
    if (kind == MotionKind::home) return bit(c.feeding_on_ ? T::arrived : T::arrived_idle);
    return bit(T::arrived);
  }

  static TriggerSet derive(const Controller& c, const Input& in, Command cmd, double now) {
    const ControllerConfig& k = c.config_;
    TriggerSet set = 0;
    const Trigger ct = command_trigger(cmd);
    if (ct != T::none && !(ct == T::cmd_bite_now && c.learning())) set |= bit(ct);
    if (in.servo_fault) set |= bit(T::servo_fault);
    if (!c.frame_seen_ || now - c.last_frame_t_s_ > k.stale_frame_s) set |= bit(T::camera_stale);
    if (c.no_face_run_ >= k.face_lost_frames) set |= bit(T::face_lost);
    if (c.head_down_run_ >= k.head_down_frames) set |= bit(T::head_down);
    set |= mouth_position_triggers(c, in);
    set |= motion_triggers(c, in.motion);
    if (c.closed_run_ >= k.confirm_frames && c.open_seen_) set |= bit(T::mouth_closed_confirmed);
    if (c.state_ == S::pausing && now - c.state_since_s_ >= k.pause_s &&
        c.open_run_ >= k.confirm_frames) {
      set |= bit(T::pause_elapsed);
    }
    if (in.has_frame && c.open_run_ >= k.confirm_frames && !c.learning()) {
      set |= bit(T::mouth_open_confirmed);
    }
    return set;
  }

  static Choice select(const Controller& c, TriggerSet set) {
    for (Trigger t : kPriority) {
      if ((set & bit(t)) == 0) continue;
      if (const Transition* row = find_row(c.state_, t)) return Choice{row, t, arm::Refusal::none};
    }
    return Choice{};
  }

  // Checks the stand-off and entry points for the current mouth; on success stores them.
  static arm::Refusal check_targets(Controller& c) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const CameraPointMm mouth = c.mouth_known_ ? c.mouth_cam_mm_ : CameraPointMm{nan, nan, nan};
    const arm::ArmPointMm m = c.arm_.config().camera_to_arm.apply(mouth);
    const arm::ArmPointMm standoff{m.x_mm, m.y_mm - c.config_.standoff_mm, m.z_mm};
    const arm::ArmPointMm entry{m.x_mm, m.y_mm + c.config_.entry_depth_mm, m.z_mm};
    arm::Refusal r = c.arm_.solve(standoff).reason;
    if (r == arm::Refusal::none) r = c.arm_.solve(entry).reason;
    if (r != arm::Refusal::none) return r;
    c.aim_cam_mm_ = mouth;
    c.standoff_tip_mm_ = {standoff.x_mm, standoff.y_mm};
    c.entry_tip_mm_ = {entry.x_mm, entry.y_mm};
    return r;
  }

  // For rows that aim at the mouth: a refused target turns into out_of_plane / unreachable.
  static Choice confirm_targets(Controller& c, Choice ch, double now, Output& out) {
    if (ch.row->outcome != O::approach && ch.row->outcome != O::back_to_standoff &&
        ch.row->outcome != O::enter)
      return ch;
    const arm::Refusal r = check_targets(c);
    if (r == arm::Refusal::none) {
      if (ch.trigger != T::mouth_drifted && ch.row->outcome != O::enter)
        c.origin_cam_mm_ = c.aim_cam_mm_;
      return ch;
    }
    Event e;
    e.t_s = now;
    e.kind = EventKind::target_refused;
    e.from = e.to = c.state_;
    e.trigger = ch.trigger;
    e.refusal = r;
    push(out, e);
    const Trigger t = r == arm::Refusal::out_of_plane ? T::out_of_plane : T::unreachable;
    return Choice{find_row(c.state_, t), t, r};
  }

  static void new_goal(Controller& c, MotionKind kind, arm::PlanarPointMm tip, double speed,
                       Output& out) {
    c.goal_ = MotionGoal{kind, c.next_goal_id_++, tip, speed};
    out.new_goal = true;
  }

  static void retract(Controller& c, Output& out) {
    const ControllerConfig& k = c.config_;
    if (c.retract_via_standoff_) {
      const double speed =
          c.released_ ? std::min(k.entry_speed_mm_s, k.release_speed_mm_s) : k.entry_speed_mm_s;
      new_goal(c, MotionKind::withdraw, c.standoff_tip_mm_, speed, out);
    } else {
      new_goal(c, MotionKind::home, {}, c.released_ ? k.release_speed_mm_s : k.approach_speed_mm_s,
               out);
    }
  }

  static void act(Controller& c, Outcome o, Trigger t, Output& out) {
    const ControllerConfig& k = c.config_;
    switch (o) {
      case O::approach:
        c.open_seen_ = t == T::mouth_open_confirmed;
        [[fallthrough]];
      case O::back_to_standoff:
        new_goal(c, MotionKind::standoff, c.standoff_tip_mm_, k.approach_speed_mm_s, out);
        break;
      case O::enter:
        c.retract_via_standoff_ = true;
        new_goal(c, MotionKind::enter, c.entry_tip_mm_, k.entry_speed_mm_s, out);
        break;
      case O::retract:
        retract(c, out);
        break;
      case O::hold:
        new_goal(c, MotionKind::hold, {}, 0.0, out);
        break;
      case O::none:
      case O::stay:
        break;
    }
  }

  // What a trigger changes besides the state and the goal.
  static void side_effects(Controller& c, Trigger t, State from) {
    if (t == T::cmd_start) c.feeding_on_ = true;
    if (t == T::cmd_pause || t == T::cmd_home) c.feeding_on_ = false;
    if (t == T::cmd_release) {
      c.feeding_on_ = false;  // after a release the arm parks at home; `start` resumes
      c.released_ = true;
    }
    if (t == T::withdrawn) c.retract_via_standoff_ = false;
    if (t == T::mouth_closed_confirmed && from == S::in_mouth) c.bite_taken_ = true;
  }

  static void arrive_home(Controller& c, double now, Output& out) {
    c.released_ = false;
    if (!c.bite_taken_) return;
    c.bite_taken_ = false;
    ++c.bites_;
    Event e;
    e.t_s = now;
    e.kind = EventKind::bite_done;
    e.from = S::retracting;
    e.to = c.state_;
    e.value1 = c.bites_;
    push(out, e);
  }

  static void apply(Controller& c, const Choice& ch, double now, Output& out) {
    const State from = c.state_;
    side_effects(c, ch.trigger, from);
    c.state_ = ch.row->to;
    if (c.state_ != from) c.state_since_s_ = now;
    act(c, ch.row->outcome, ch.trigger, out);
    Event e;
    e.t_s = now;
    e.kind = EventKind::transition;
    e.from = from;
    e.to = c.state_;
    e.trigger = ch.trigger;
    e.refusal = ch.refusal;
    push(out, e);
    if (from == S::retracting && (c.state_ == S::waiting || c.state_ == S::home)) {
      arrive_home(c, now, out);
    }
    if (from != S::waiting && c.state_ == S::waiting) begin_baseline(c, now, out);
  }

  // A command that was active and had a row but lost to a higher-priority trigger is kept for
  // the next step (it is dropped there unless it has a row in the new state); stopped drops
  // it at once (nothing but release acts there).
  static void keep_command(Controller& c, Command cmd, TriggerSet set, State before,
                           Trigger picked) {
    const Trigger ct = command_trigger(cmd);
    const bool outranked =
        ct != T::none && (set & bit(ct)) != 0 && picked != ct && find_row(before, ct) != nullptr;
    c.pending_command_ = outranked && c.state_ != S::stopped ? cmd : Command::none;
  }

  static double advance_clock(Controller& c, double t) {
    if (std::isfinite(t) && (!c.clock_started_ || t > c.last_t_s_)) c.last_t_s_ = t;
    if (!c.clock_started_) c.state_since_s_ = c.last_t_s_;
    c.clock_started_ = true;
    return c.last_t_s_;
  }
};

// ---------------------------------------------------------------------------------------------

Controller::Controller(const ControllerConfig& config, const arm::Arm& arm)
    : config_(config), arm_(arm) {
  config_.validate();
  arm::validate(arm_.config());
  baseline_.open_on = config_.open_on;
  baseline_.open_off = config_.open_off;
}

Output Controller::step(const Input& input) {
  Output out;
  const double now = Impl::advance_clock(*this, input.t_s);
  if (input.has_frame) Impl::observe(*this, input.frame, now);
  Impl::update_learning(*this, now, out);
  const Command cmd = input.command != Command::none ? input.command : pending_command_;
  const State before = state_;
  const TriggerSet set = Impl::derive(*this, input, cmd, now);
  Impl::Choice choice = Impl::select(*this, set);
  const Trigger picked = choice.trigger;
  if (choice.row != nullptr) choice = Impl::confirm_targets(*this, choice, now, out);
  if (choice.row != nullptr) Impl::apply(*this, choice, now, out);
  Impl::keep_command(*this, cmd, set, before, picked);
  out.state = state_;
  out.goal = goal_;
  return out;
}

void Controller::set_config(const ControllerConfig& config) {
  config.validate();
  config_ = config;
  if (!baseline_.learned) {
    baseline_.open_on = config_.open_on;
    baseline_.open_off = config_.open_off;
  }
}

State Controller::state() const { return state_; }
const Baseline& Controller::baseline() const { return baseline_; }
int Controller::bites_completed() const { return bites_; }
const MotionGoal& Controller::goal() const { return goal_; }
const CameraPointMm& Controller::aim_cam_mm() const { return aim_cam_mm_; }
bool Controller::learning() const { return state_ == S::waiting && !baseline_ready_; }

namespace {

struct Fnv {
  std::uint64_t h = 1469598103934665603ull;
  void bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  }
  template <class V>
  void add(const V& v) {
    bytes(&v, sizeof v);
  }
  void add(const CameraPointMm& p) { add(p.x_mm), add(p.y_mm), add(p.z_mm); }
  void add(const arm::PlanarPointMm& p) { add(p.x_mm), add(p.y_mm); }
};

}  // namespace

std::uint64_t Controller::fingerprint() const {
  // Each duration is only ever compared with one threshold and only grows until it is reset,
  // so every value past that threshold behaves alike: collapse those to one marker.
  constexpr double kPast = -2.0;
  const auto since = [&](bool set, double t, double threshold, bool strict) {
    if (!set) return -1.0;
    const double d = last_t_s_ - t;
    return (strict ? d > threshold : d >= threshold) ? kPast : d;
  };
  Fnv f;
  f.add(state_), f.add(goal_.kind), f.add(goal_.tip_mm), f.add(goal_.speed_mm_s);
  f.add(baseline_.learned), f.add(baseline_.closed), f.add(baseline_.open);
  f.add(baseline_.open_on), f.add(baseline_.open_off), f.add(baseline_ready_);
  f.add(since(frame_seen_, last_frame_t_s_, config_.stale_frame_s, true));
  // state_since_ only matters while pausing (entering pausing resets it).
  f.add(since(state_ == S::pausing, state_since_s_, config_.pause_s, false));
  f.add(since(learn_started_ && learning(), learn_since_s_, config_.baseline_s, false));
  f.add(open_run_), f.add(closed_run_), f.add(no_face_run_), f.add(head_down_run_);
  f.add(open_seen_), f.add(feeding_on_), f.add(released_), f.add(bite_taken_);
  f.add(retract_via_standoff_), f.add(pending_command_), f.add(mouth_known_);
  f.add(entry_opening_);
  f.add(mouth_cam_mm_), f.add(aim_cam_mm_), f.add(origin_cam_mm_), f.add(standoff_tip_mm_),
      f.add(entry_tip_mm_);
  f.add(sample_count_);
  f.bytes(samples_.data(), static_cast<std::size_t>(sample_count_) * sizeof(float));
  return f.h;
}

}  // namespace mealassist::control
