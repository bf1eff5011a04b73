// The feeding controller (SPEC 7): a pure state machine. Time is a parameter; no I/O, no
// clocks, no threads, no heap allocation per step. The pipeline calls step() once per
// processed frame pair and once per servo tick; the controller answers with its state, at most
// one new motion goal and the events of that step. The transitions are one table
// (transition_table()); step() looks every change up in it, and docs/controller.md draws it.
//
// A bite: waiting -> (mouth open confirmed for N frames, target reachable) approaching the
// stand-off point in front of the mouth -> pausing there -> (still open) entering along the
// spoon's axis -> in_mouth until the mouth closes (the lips take the food) -> retracting (back
// out to the stand-off, then home) -> waiting.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "mealassist/arm/arm.hpp"

namespace mealassist::control {

/// The controller's states.
enum class State : std::uint8_t {
  home,         ///< at (or going to) home, feeding paused: nothing starts until `start`
  waiting,      ///< at home, feeding on: waiting for an open mouth (learns the baseline first)
  approaching,  ///< moving to the stand-off point in front of the mouth
  pausing,      ///< at the stand-off point, for pause_s, the mouth must stay open
  entering,     ///< moving along +y from the stand-off point to the entry point
  in_mouth,     ///< at the entry point, until the mouth closes
  retracting,   ///< withdrawing to the stand-off point (when past it), then going home
  stopped,      ///< emergency stop or servo fault: no motion until released
};
inline constexpr int kStateCount = 8;
std::string_view to_string(State s);

/// What the pipeline measured on one frame pair (all values filtered over time by the pipeline).
struct Observation {
  double t_s = 0.0;            ///< grab time of the pair, s (same clock as Input::t_s)
  bool face = false;           ///< a face found in both views, the views consistent
  bool head_down = false;      ///< head hangs down (either view, or the 3D face pose)
  bool mouth_valid = false;    ///< mouth_cam_mm is a measured 3D mouth centre
  CameraPointMm mouth_cam_mm;  ///< mouth centre, camera (rig) frame, mm
  /// Mouth-opening signal: inner-lip gap / mouth width (0 closed .. ~0.6 wide open); NaN when
  /// not measured this frame.
  double opening = 0.0;
};

/// Commands from the person or caregiver (CLI signals, the dashboard).
enum class Command : std::uint8_t {
  none,
  start,     ///< feeding on: home -> waiting
  pause,     ///< feeding off: retract if needed, then home (idle)
  bite_now,  ///< waiting: approach now without waiting for an open mouth (entering still
             ///< needs an open mouth confirmed)
  go_home,   ///< retract, then home (idle); same as pause
  estop,     ///< emergency stop: hold still, nothing moves until release
  release,   ///< release the emergency stop (or clear a servo fault): retract home slowly
};
std::string_view to_string(Command c);

/// What a motion goal asks the motion executor for. Tip targets are in the arm frame's plane
/// (the spoon is always parallel to +y).
enum class MotionKind : std::uint8_t {
  none,
  hold,      ///< stop where the arm is now (e-stop, servo fault): send nothing more
  home,      ///< joint move to the home pose
  standoff,  ///< joint move to tip_mm (the stand-off point)
  enter,     ///< straight line of the tip from the stand-off point to tip_mm (entry point)
  withdraw,  ///< straight line of the tip back to tip_mm (the stand-off point)
};
std::string_view to_string(MotionKind k);

struct MotionGoal {
  MotionKind kind = MotionKind::none;
  int id = 0;                 ///< increases with every new goal
  arm::PlanarPointMm tip_mm;  ///< target of standoff / enter / withdraw
  double speed_mm_s = 0.0;    ///< tip speed limit for the move (approach or entry speed)
};

/// How the motion executor is doing with the latest goal.
struct MotionStatus {
  int goal_id = 0;       ///< the goal this status is about
  bool arrived = false;  ///< the goal's trajectory has finished
  bool refused = false;  ///< the goal could not be planned (unreachable, limits)
  arm::Refusal refusal = arm::Refusal::none;
  /// no move to the goal could be planned from the moving state: the arm stops first (its
  /// shortest stop inside the limits), then moves from rest
  bool stop_first = false;
};

/// One step's input: time, and whatever happened since the last step.
struct Input {
  double t_s = 0.0;
  bool has_frame = false;  ///< a new frame pair was processed (frame is valid)
  Observation frame;
  Command command = Command::none;
  MotionStatus motion;
  bool servo_fault = false;  ///< the last servo command failed (timeout, bad reply)
};

/// Why something happened.
enum class EventKind : std::uint8_t {
  transition,      ///< a state change (from -> to), with its trigger
  baseline_ready,  ///< the person's closed / open mouth learned (values in the event)
  target_refused,  ///< a stand-off / entry point failed the arm's checks (no motion)
  bite_done,       ///< a bite completed (home again after in_mouth)
};

/// What made the controller act (the guards of the transition table).
enum class Trigger : std::uint8_t {
  none,
  cmd_start,
  cmd_pause,
  cmd_bite_now,
  cmd_home,
  cmd_estop,
  cmd_release,
  mouth_open_confirmed,    ///< open for confirm_frames frames (hysteresis, baseline)
  mouth_closed_confirmed,  ///< closed for confirm_frames frames
  arrived,                 ///< the motion reached its goal
  pause_elapsed,           ///< pause_s at the stand-off with the mouth open
  face_lost,               ///< no consistent face for face_lost_frames frames
  head_down,               ///< head drop for head_down_frames frames
  head_moved,              ///< mouth moved more than head_move_limit_mm from the aim
  camera_stale,            ///< no frame for stale_frame_s
  servo_fault,             ///< a servo command failed
  out_of_plane,            ///< the mouth is off the arm's plane (|z| > tolerance)
  unreachable,             ///< the stand-off or entry point cannot be reached (or a goal refused)
  withdrawn,               ///< a withdraw reached the stand-off point: go on home
  arrived_idle,            ///< home reached with feeding off (pause / go_home / a release)
  mouth_drifted,           ///< approaching / pausing: the mouth moved more than track_mm (but
                           ///< less than head_move_limit_mm) from the aim: re-aim
};
inline constexpr int kTriggerCount = 21;
std::string_view to_string(Trigger t);

struct Event {
  double t_s = 0.0;
  EventKind kind = EventKind::transition;
  State from = State::home;
  State to = State::home;
  Trigger trigger = Trigger::none;
  arm::Refusal refusal = arm::Refusal::none;  ///< target_refused
  double value1 = 0.0;  ///< baseline_ready: closed opening; bite_done: bite number
  double value2 = 0.0;  ///< baseline_ready: open opening
};

inline constexpr int kMaxEventsPerStep = 4;

struct Output {
  State state = State::home;
  bool new_goal = false;  ///< goal below is new: the executor replaces its motion with it
  MotionGoal goal;        ///< the latest goal (also when not new)
  std::array<Event, kMaxEventsPerStep> events{};
  int event_count = 0;
  std::span<const Event> event_list() const {
    return {events.data(), static_cast<std::size_t>(event_count)};
  }
};

/// The outcome a transition leads to (docs' safety table).
enum class Outcome : std::uint8_t {
  none,              ///< stays / normal progress
  approach,          ///< go to the stand-off point
  enter,             ///< go in
  retract,           ///< back out to the stand-off if past it, then home
  back_to_standoff,  ///< re-aim at the stand-off point of the current mouth
  hold,              ///< hold still (no command) until released
  stay,              ///< no motion starts (e.g. target refused while waiting)
};
std::string_view to_string(Outcome o);

/// One row of the transition table: in state `from`, `trigger` leads to `to` with `outcome`.
struct Transition {
  State from;
  Trigger trigger;
  State to;
  Outcome outcome;
};

/// The whole table, in a fixed order (also drawn by mermaid_diagram()).
std::span<const Transition> transition_table();
/// The table as a Mermaid stateDiagram-v2 (docs/controller.md carries it; a test checks).
std::string mermaid_diagram();

/// The controller's settings (units in the names). validate() throws ConfigError naming the
/// field and its allowed range.
struct ControllerConfig {
  int confirm_frames = 3;      ///< frames a mouth state must hold (1..30)
  int face_lost_frames = 2;    ///< frames without a face before face_lost (1..30)
  int head_down_frames = 2;    ///< frames of head drop before head_down (1..30)
  double stale_frame_s = 0.1;  ///< no frame for this long -> camera_stale (0.02..2)
  /// Fixed open / close thresholds on the opening (used until the baseline is learned, or
  /// when it could not be): open when > open_on, closed when < open_off (hysteresis).
  double open_on = 0.20;   ///< (0..1), > open_off
  double open_off = 0.12;  ///< (0..1)
  /// Per-person baseline: learned over the first baseline_s of frames with a face after start.
  double baseline_s = 3.0;          ///< 0 = no learning, fixed thresholds (0..30)
  double baseline_min_span = 0.08;  ///< open - closed must be at least this to use it (0..1)
  double baseline_on_frac = 0.5;    ///< open_on = closed + frac * (open - closed) (0..1)
  double baseline_off_frac = 0.3;   ///< open_off = closed + frac * (open - closed) (0..1), < on
  double standoff_mm = 40.0;        ///< stand-off point this far in front of the mouth (10..150)
  double entry_depth_mm =
      10.0;              ///< entry point this far past the mouth centre (0..kMaxEntryDepthMm)
  double pause_s = 1.0;  ///< pause at the stand-off (0..10)
  double approach_speed_mm_s = 150.0;  ///< tip speed to the stand-off (10..400)
  double entry_speed_mm_s = 40.0;      ///< tip speed in and out of the mouth (5..100), <= approach
  double head_move_limit_mm = 25.0;    ///< mouth moving more than this from the aim (5..200)
  /// While approaching or pausing, the stand-off point follows a mouth that drifts more than
  /// this from the aim (0 = off; 0..50, below head_move_limit_mm); the entry point is always
  /// taken from the mouth as it is when the pause ends. head_move_limit_mm counts from where
  /// the mouth was when the bite began, so a fast large movement is not followed.
  double track_mm = 3.0;
  double release_speed_mm_s = 60.0;  ///< tip speed of the retraction after a release (5..400)
  void validate() const;
};
/// The entry depth can never be configured deeper than this (mm past the mouth centre).
inline constexpr double kMaxEntryDepthMm = 30.0;

/// The learned per-person mouth baseline.
struct Baseline {
  bool learned = false;  ///< from the person (else the fixed thresholds are used)
  double closed = 0.0;   ///< typical closed opening
  double open = 0.0;     ///< typical open opening
  double open_on = 0.0;  ///< thresholds in use
  double open_off = 0.0;
};

/// The controller. A value type: copy it to explore futures (the tests do).
class Controller {
 public:
  /// Throws ConfigError when config.validate() or arm::validate(arm.config()) does.
  Controller(const ControllerConfig& config, const arm::Arm& arm);

  /// Changes the settings while running (a caregiver's speeds, stand-off, pause). Throws
  /// ConfigError (nothing changes) when config.validate() does. The learned baseline stays.
  void set_config(const ControllerConfig& config);
  const ControllerConfig& config() const { return config_; }

  /// One step at input.t_s (t must not go backwards; a step with an earlier t is treated as
  /// happening at the last t).
  Output step(const Input& input);

  State state() const;
  const Baseline& baseline() const;
  int bites_completed() const;
  /// The latest goal (kind none before the first).
  const MotionGoal& goal() const;
  /// The mouth the current approach / entry aims at (camera frame).
  const CameraPointMm& aim_cam_mm() const;
  /// True while the baseline is being learned (waiting; no bite starts).
  bool learning() const;
  /// Hash of the dynamic state that decides future behaviour (durations relative to the last
  /// step, each one collapsed once past the threshold it is compared with; goal ids and the
  /// bite count left out): equal fingerprints behave alike. For state-space exploration.
  std::uint64_t fingerprint() const;

 private:
  // Implementation state: plain values, fixed size (no heap).
  struct Impl;  // the step's helpers, in controller.cpp
  ControllerConfig config_;
  arm::Arm arm_;
  State state_ = State::home;
  MotionGoal goal_{};
  int next_goal_id_ = 1;
  Baseline baseline_{};
  bool baseline_ready_ = false;  // learned or given up: thresholds final
  double entry_opening_ = 0.0;   // highest opening seen while the spoon went in
  int bites_ = 0;
  bool clock_started_ = false;
  double last_t_s_ = 0.0;
  bool frame_seen_ = false;
  double last_frame_t_s_ = 0.0;
  double state_since_s_ = 0.0;
  // Runs of consecutive frames (capped at their thresholds).
  int open_run_ = 0;
  int closed_run_ = 0;
  int no_face_run_ = 0;
  int head_down_run_ = 0;
  bool open_seen_ = false;                   // open confirmed since this approach began
  bool feeding_on_ = false;                  // start .. pause / go_home / release
  bool released_ = false;                    // retracting after a release: release speed
  bool bite_taken_ = false;                  // in_mouth ended by the mouth closing
  bool retract_via_standoff_ = false;        // the spoon may be past the stand-off point
  Command pending_command_ = Command::none;  // a command outranked last step
  bool mouth_known_ = false;                 // the latest frame measured the mouth
  CameraPointMm mouth_cam_mm_{};             // latest measured mouth
  CameraPointMm aim_cam_mm_{};               // mouth the current goals were computed from
  CameraPointMm origin_cam_mm_{};            // mouth when the bite (or its last re-aim) began
  arm::PlanarPointMm standoff_tip_mm_{};
  arm::PlanarPointMm entry_tip_mm_{};
  // Baseline learning: opening samples (fixed capacity; learning ends early when full).
  static constexpr int kBaselineSamples = 1024;
  std::array<float, kBaselineSamples> samples_{};
  int sample_count_ = 0;
  bool learn_started_ = false;
  double learn_since_s_ = 0.0;
};

}  // namespace mealassist::control
