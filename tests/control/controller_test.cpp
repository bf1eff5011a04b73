// The feeding controller: the bite sequence, the mouth signal (confirmation, hysteresis,
// baseline), every safety outcome from every state it applies to, refused targets, the e-stop,
// ignored inputs, config validation, the table and its diagram, and an exhaustive exploration
// of input sequences.
#include "mealassist/control/controller.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <set>
#include <sstream>
#include <string>
#include <unordered_set>
#include <vector>

#include "mealassist/common/error.hpp"

namespace mealassist::control {
namespace {

constexpr double kDt = 1.0 / 32.0;  // frame period (exact in binary)
constexpr double kOpen = 0.30;
constexpr double kClosed = 0.05;
constexpr double kHalf = 0.16;  // between open_off (0.12) and open_on (0.20)

// Default arm: camera (X, Y, Z) -> arm (-X, Z - 350, Y).
// With the default joint limits and safe counts the tip reaches y = 155..215 mm at x = 0, so
// the stand-off (mouth - 40) and the entry point (mouth + 10) both fit for a mouth at y = 200.
const CameraPointMm kMouth{0.0, 0.0, 550.0};        // arm (0, 200, 0)
const CameraPointMm kMouthMoved{40.0, 0.0, 550.0};  // arm (-40, 200, 0), 40 mm away
const CameraPointMm kMouthHigh{0.0, 20.0, 550.0};   // arm z = 20 > 10 mm tolerance
const CameraPointMm kMouthFar{0.0, 0.0, 650.0};     // stand-off at y = 260: too far
const CameraPointMm kMouthDeep{0.0, 0.0, 570.0};    // stand-off y = 180 ok, entry y = 230 not

ControllerConfig test_config() {
  ControllerConfig c;
  c.baseline_s = 0.0;  // fixed thresholds unless a test learns
  c.pause_s = 0.25;
  c.stale_frame_s = 0.2;
  return c;
}

bool has_transition(const Output& out, State from, State to, Trigger t) {
  for (const Event& e : out.event_list()) {
    if (e.kind == EventKind::transition && e.from == from && e.to == to && e.trigger == t) {
      return true;
    }
  }
  return false;
}

bool has_event(const Output& out, EventKind k) {
  for (const Event& e : out.event_list()) {
    if (e.kind == k) return true;
  }
  return false;
}

// Drives one controller with frames every kDt and ticks in between.
struct Sim {
  explicit Sim(const ControllerConfig& config = test_config()) : c(config, arm::Arm{}) {}

  Controller c;
  double t = 0.0;
  CameraPointMm mouth = kMouth;
  Output out;

  Output step(Input in) {
    in.t_s = t;
    in.frame.t_s = t;
    out = c.step(in);
    return out;
  }
  Output frame(double opening, bool face = true, bool head_down = false) {
    t += kDt;
    Input in;
    in.has_frame = true;
    in.frame.face = face;
    in.frame.head_down = head_down;
    in.frame.mouth_valid = face;
    in.frame.mouth_cam_mm = mouth;
    in.frame.opening = opening;
    return step(in);
  }
  Output frames(double opening, int n) {
    for (int i = 0; i < n; ++i) frame(opening);
    return out;
  }
  Output frame_at(const CameraPointMm& m, double opening) {
    mouth = m;
    return frame(opening);
  }
  Output tick(double dt) {
    t += dt;
    return step(Input{});
  }
  Output cmd(Command command, double dt = 0.0) {
    t += dt;
    Input in;
    in.command = command;
    return step(in);
  }
  Output motion(bool arrived, bool refused, int id) {
    t += 0.005;
    Input in;
    in.motion =
        MotionStatus{id, arrived, refused, refused ? arm::Refusal::too_far : arm::Refusal::none};
    return step(in);
  }
  Output arrive() { return motion(true, false, c.goal().id); }
  Output refuse() { return motion(false, true, c.goal().id); }
  Output fault() {
    t += 0.005;
    Input in;
    in.servo_fault = true;
    return step(in);
  }
  // Open frames until the pause has elapsed (the step that enters).
  Output open_until(State s) {
    for (int i = 0; i < 200 && c.state() != s; ++i) frame(kOpen);
    return out;
  }

  // From a fresh controller along the normal bite to state s (stopped: an e-stop in waiting).
  void go_to(State s) {
    if (s == State::home) return;
    cmd(Command::start);
    if (s == State::waiting) return;
    if (s == State::stopped) {
      cmd(Command::estop);
      return;
    }
    frames(kOpen, 3);
    if (s == State::approaching) return;
    arrive();
    if (s == State::pausing) return;
    open_until(State::entering);
    if (s == State::entering) return;
    arrive();
    if (s == State::in_mouth) return;
    frames(kClosed, 3);
  }
};

// ---------------------------------------------------------------------------------------------
// The bite.

TEST(Controller, FullBiteApproachesPausesEntersWaitsForCloseRetractsAndCountsTheBite) {
  Sim s;
  EXPECT_EQ(s.c.state(), State::home);
  s.cmd(Command::start);
  EXPECT_EQ(s.c.state(), State::waiting);
  s.frames(kOpen, 3);
  ASSERT_EQ(s.c.state(), State::approaching);
  EXPECT_TRUE(s.out.new_goal);
  EXPECT_EQ(s.out.goal.kind, MotionKind::standoff);
  EXPECT_DOUBLE_EQ(s.out.goal.tip_mm.x_mm, 0.0);
  EXPECT_DOUBLE_EQ(s.out.goal.tip_mm.y_mm, 160.0);  // mouth y 200 - standoff 40
  EXPECT_DOUBLE_EQ(s.out.goal.speed_mm_s, 150.0);
  const int approach_id = s.out.goal.id;

  s.arrive();
  ASSERT_EQ(s.c.state(), State::pausing);
  EXPECT_FALSE(s.out.new_goal);
  s.frames(kOpen, 7);  // 7 / 32 s < pause 0.25 s
  EXPECT_EQ(s.c.state(), State::pausing);
  s.frame(kOpen);  // 8 / 32 s = the pause
  ASSERT_EQ(s.c.state(), State::entering);
  EXPECT_TRUE(s.out.new_goal);
  EXPECT_EQ(s.out.goal.kind, MotionKind::enter);
  EXPECT_DOUBLE_EQ(s.out.goal.tip_mm.y_mm, 210.0);  // mouth + entry depth 10
  EXPECT_DOUBLE_EQ(s.out.goal.speed_mm_s, 40.0);
  EXPECT_GT(s.out.goal.id, approach_id);

  s.arrive();
  ASSERT_EQ(s.c.state(), State::in_mouth);
  s.frames(kOpen, 10);
  EXPECT_EQ(s.c.state(), State::in_mouth);
  s.frames(kClosed, 2);
  EXPECT_EQ(s.c.state(), State::in_mouth);
  s.frame(kClosed);
  ASSERT_EQ(s.c.state(), State::retracting);
  EXPECT_EQ(s.out.goal.kind, MotionKind::withdraw);
  EXPECT_DOUBLE_EQ(s.out.goal.tip_mm.y_mm, 160.0);
  EXPECT_DOUBLE_EQ(s.out.goal.speed_mm_s, 40.0);

  s.arrive();
  EXPECT_EQ(s.c.state(), State::retracting);
  EXPECT_EQ(s.out.goal.kind, MotionKind::home);
  EXPECT_TRUE(has_transition(s.out, State::retracting, State::retracting, Trigger::withdrawn));
  EXPECT_EQ(s.c.bites_completed(), 0);
  s.arrive();
  EXPECT_EQ(s.c.state(), State::waiting);
  EXPECT_TRUE(has_event(s.out, EventKind::bite_done));
  EXPECT_EQ(s.c.bites_completed(), 1);

  // The next bite needs a newly opened mouth.
  s.frames(kClosed, 5);
  EXPECT_EQ(s.c.state(), State::waiting);
  s.frames(kOpen, 3);
  EXPECT_EQ(s.c.state(), State::approaching);
}

TEST(Controller, EntersOnlyAfterOpenConfirmedForNFrames) {
  Sim s;
  s.go_to(State::waiting);
  s.frames(kOpen, 2);
  EXPECT_EQ(s.c.state(), State::waiting);
  s.frame(kOpen);
  ASSERT_EQ(s.c.state(), State::approaching);
  s.arrive();
  ASSERT_EQ(s.c.state(), State::pausing);
  // The pause passes with a half-open mouth: no entry (and no retraction either).
  s.frames(kHalf, 12);
  EXPECT_EQ(s.c.state(), State::pausing);
  s.frames(kOpen, 2);
  EXPECT_EQ(s.c.state(), State::pausing);
  s.frame(kOpen);
  EXPECT_EQ(s.c.state(), State::entering);
}

TEST(Controller, PauseElapsesOnATickWithoutAFrame) {
  Sim s;
  s.go_to(State::pausing);
  s.frames(kOpen, 3);
  EXPECT_EQ(s.c.state(), State::pausing);
  s.tick(0.15);  // 0.24 s since arrival... still short
  s.tick(0.02);
  EXPECT_EQ(s.c.state(), State::entering);
}

TEST(Controller, BiteNowApproachesAClosedMouthButEntersOnlyOnceItIsOpen) {
  Sim s;
  s.go_to(State::waiting);
  s.frames(kClosed, 5);
  s.cmd(Command::bite_now);
  ASSERT_EQ(s.c.state(), State::approaching);
  EXPECT_EQ(s.out.goal.kind, MotionKind::standoff);
  s.frames(kClosed, 3);  // already closed: not a closing, the approach goes on
  EXPECT_EQ(s.c.state(), State::approaching);
  s.arrive();
  s.frames(kClosed, 20);  // pause long over, mouth closed: wait
  EXPECT_EQ(s.c.state(), State::pausing);
  s.frames(kOpen, 3);
  EXPECT_EQ(s.c.state(), State::entering);
}

TEST(Controller, BiteNowOpenedThenClosedRetracts) {
  Sim s;
  s.go_to(State::waiting);
  s.frames(kClosed, 3);
  s.cmd(Command::bite_now);
  s.arrive();
  s.frames(kOpen, 3);
  s.frames(kClosed, 3);
  EXPECT_EQ(s.c.state(), State::retracting);
}

TEST(Controller, BiteNowWithoutAMeasuredMouthIsRefused) {
  Sim s;
  s.go_to(State::waiting);
  s.frame(kOpen, /*face=*/false);
  s.cmd(Command::bite_now);
  EXPECT_EQ(s.c.state(), State::waiting);
  EXPECT_FALSE(s.out.new_goal);
  ASSERT_TRUE(has_event(s.out, EventKind::target_refused));
  EXPECT_EQ(s.out.events[0].refusal, arm::Refusal::non_finite);
}

// ---------------------------------------------------------------------------------------------
// Mouth signal.

TEST(Controller, HalfOpenFramesBreakTheOpenRun) {
  Sim s;
  s.go_to(State::waiting);
  s.frames(kOpen, 2);
  s.frame(kHalf);
  s.frames(kOpen, 2);
  EXPECT_EQ(s.c.state(), State::waiting);
  s.frames(kHalf, 30);
  EXPECT_EQ(s.c.state(), State::waiting);
}

TEST(Controller, HysteresisKeepsTheMouthOpenUntilBelowOpenOff) {
  Sim s;
  s.go_to(State::in_mouth);
  s.frames(0.15, 20);  // below open_on but above open_off: not a closing
  s.frames(0.13, 20);
  EXPECT_EQ(s.c.state(), State::in_mouth);
  s.frames(0.11, 3);  // below open_off for 3 frames
  EXPECT_EQ(s.c.state(), State::retracting);
}

TEST(Controller, FramesWithoutAFaceOrWithNanOpeningResetTheRuns) {
  Sim s;
  s.go_to(State::waiting);
  s.frames(kOpen, 2);
  s.frame(kOpen, /*face=*/false);
  s.frames(kOpen, 2);
  EXPECT_EQ(s.c.state(), State::waiting);
  s.frame(std::numeric_limits<double>::quiet_NaN());
  s.frames(kOpen, 2);
  EXPECT_EQ(s.c.state(), State::waiting);
  s.frame(kOpen);
  EXPECT_EQ(s.c.state(), State::approaching);
}

TEST(Controller, ConfirmFramesIsConfigurable) {
  ControllerConfig cfg = test_config();
  cfg.confirm_frames = 5;
  Sim s(cfg);
  s.go_to(State::waiting);
  s.frames(kOpen, 4);
  EXPECT_EQ(s.c.state(), State::waiting);
  s.frame(kOpen);
  EXPECT_EQ(s.c.state(), State::approaching);
}

// ---------------------------------------------------------------------------------------------
// Baseline.

ControllerConfig learning_config() {
  ControllerConfig c = test_config();
  c.baseline_s = 1.0;
  return c;
}

// Frames with the given pattern of openings until the baseline_ready event.
Output learn(Sim& s, const std::vector<double>& pattern) {
  for (std::size_t i = 0; i < 200; ++i) {
    s.frame(pattern[i % pattern.size()]);
    if (has_event(s.out, EventKind::baseline_ready)) return s.out;
  }
  ADD_FAILURE() << "no baseline_ready";
  return s.out;
}

TEST(Controller, BaselineLearnsASmallMouthAndLowersTheThresholds) {
  Sim s(learning_config());
  s.cmd(Command::start);
  EXPECT_TRUE(s.c.learning());
  const double t0 = s.t + kDt;
  const Output out = learn(s, {0.01, 0.01, 0.15});
  EXPECT_GE(s.t - t0, 1.0 - 1e-9);
  EXPECT_LT(s.t - t0, 1.0 + kDt);
  const Baseline& b = s.c.baseline();
  EXPECT_TRUE(b.learned);
  EXPECT_FALSE(s.c.learning());
  EXPECT_NEAR(b.closed, 0.01, 1e-6);
  EXPECT_NEAR(b.open, 0.15, 1e-6);
  EXPECT_NEAR(b.open_on, 0.01 + 0.5 * 0.14, 1e-6);
  EXPECT_NEAR(b.open_off, 0.01 + 0.3 * 0.14, 1e-6);
  for (const Event& e : out.event_list()) {
    if (e.kind != EventKind::baseline_ready) continue;
    EXPECT_NEAR(e.value1, 0.01, 1e-6);
    EXPECT_NEAR(e.value2, 0.15, 1e-6);
  }
  // 0.12 is open for this person (not with the fixed 0.20).
  s.frames(0.12, 3);
  EXPECT_EQ(s.c.state(), State::approaching);
}

TEST(Controller, BaselineWithTooSmallASpanKeepsTheFixedThresholds) {
  Sim s(learning_config());
  s.cmd(Command::start);
  const Output out = learn(s, {0.10, 0.11, 0.12});
  const Baseline& b = s.c.baseline();
  EXPECT_FALSE(b.learned);
  EXPECT_DOUBLE_EQ(b.open_on, 0.20);
  EXPECT_DOUBLE_EQ(b.open_off, 0.12);
  EXPECT_TRUE(has_event(out, EventKind::baseline_ready));
  s.frames(0.15, 5);
  EXPECT_EQ(s.c.state(), State::waiting);
  s.frames(kOpen, 3);
  EXPECT_EQ(s.c.state(), State::approaching);
}

TEST(Controller, NoBiteStartsWhileLearning) {
  Sim s(learning_config());
  s.cmd(Command::start);
  for (int i = 0; i < 31; ++i) {
    s.frame(i % 4 == 0 ? kClosed : 0.4);
    ASSERT_EQ(s.c.state(), State::waiting);
  }
  s.cmd(Command::bite_now);
  EXPECT_EQ(s.c.state(), State::waiting);
  EXPECT_FALSE(s.out.new_goal);
  EXPECT_TRUE(s.c.learning());
}

TEST(Controller, BaselineWindowStartsAtTheFirstFrameWithAFace) {
  Sim s(learning_config());
  s.cmd(Command::start);
  for (int i = 0; i < 64; ++i) s.frame(kOpen, /*face=*/false);  // 2 s without a face
  EXPECT_TRUE(s.c.learning());
  learn(s, {0.02, 0.4});
  EXPECT_TRUE(s.c.baseline().learned);
}

TEST(Controller, ZeroBaselineTimeUsesFixedThresholdsAtOnce) {
  Sim s;
  const Output out = s.cmd(Command::start);
  EXPECT_TRUE(has_event(out, EventKind::baseline_ready));
  EXPECT_FALSE(s.c.baseline().learned);
  EXPECT_FALSE(s.c.learning());
  s.frames(kOpen, 3);
  EXPECT_EQ(s.c.state(), State::approaching);
}

// ---------------------------------------------------------------------------------------------
// Refused targets.

TEST(Controller, MouthOutOfTheArmPlaneIsRefusedWithoutMotion) {
  Sim s;
  s.go_to(State::waiting);
  s.mouth = kMouthHigh;
  s.frames(kOpen, 3);
  EXPECT_EQ(s.c.state(), State::waiting);
  EXPECT_FALSE(s.out.new_goal);
  ASSERT_EQ(s.out.event_count, 2);
  EXPECT_EQ(s.out.events[0].kind, EventKind::target_refused);
  EXPECT_EQ(s.out.events[0].refusal, arm::Refusal::out_of_plane);
  EXPECT_TRUE(has_transition(s.out, State::waiting, State::waiting, Trigger::out_of_plane));
}

TEST(Controller, UnreachableMouthIsRefusedWithoutMotion) {
  Sim s;
  s.go_to(State::waiting);
  s.mouth = kMouthFar;
  s.frames(kOpen, 3);
  EXPECT_EQ(s.c.state(), State::waiting);
  EXPECT_FALSE(s.out.new_goal);
  EXPECT_EQ(s.out.events[0].kind, EventKind::target_refused);
  EXPECT_EQ(s.out.events[0].refusal, arm::Refusal::too_far);
  EXPECT_TRUE(has_transition(s.out, State::waiting, State::waiting, Trigger::unreachable));
}

TEST(Controller, EntryPointIsCheckedBeforeTheApproach) {
  const arm::Arm a;
  const arm::ArmPointMm m = a.config().camera_to_arm.apply(kMouthDeep);
  ASSERT_TRUE(a.solve(arm::ArmPointMm{m.x_mm, m.y_mm - 40.0, 0.0}).ok());  // stand-off fine
  Sim s;
  s.go_to(State::waiting);
  s.mouth = kMouthDeep;
  s.frames(kOpen, 3);
  EXPECT_EQ(s.c.state(), State::waiting);
  EXPECT_FALSE(s.out.new_goal);
  EXPECT_EQ(s.out.events[0].refusal, arm::Refusal::too_far);
}

TEST(Controller, HeadMovedToAnUnreachableMouthRetracts) {
  Sim s;
  s.go_to(State::pausing);
  s.frame_at(kMouthFar, kOpen);
  EXPECT_EQ(s.c.state(), State::retracting);
  EXPECT_EQ(s.out.goal.kind, MotionKind::home);
  EXPECT_TRUE(has_event(s.out, EventKind::target_refused));
  EXPECT_TRUE(has_transition(s.out, State::pausing, State::retracting, Trigger::unreachable));
}

TEST(Controller, RefusedMotionRetractsAndARefusedRetractionHolds) {
  {
    Sim s;
    s.go_to(State::approaching);
    s.refuse();
    EXPECT_EQ(s.c.state(), State::retracting);
    EXPECT_EQ(s.out.goal.kind, MotionKind::home);
  }
  {
    Sim s;
    s.go_to(State::entering);
    s.refuse();
    EXPECT_EQ(s.c.state(), State::retracting);
    EXPECT_EQ(s.out.goal.kind, MotionKind::withdraw);
  }
  for (bool home_goal : {false, true}) {
    Sim s;
    s.go_to(State::retracting);  // withdrawing
    if (home_goal) s.arrive();
    ASSERT_EQ(s.out.goal.kind, home_goal ? MotionKind::home : MotionKind::withdraw);
    s.refuse();
    EXPECT_EQ(s.c.state(), State::stopped);
    EXPECT_EQ(s.out.goal.kind, MotionKind::hold);
  }
}

TEST(Controller, StatusOfAnOlderGoalIsIgnored) {
  Sim s;
  s.go_to(State::approaching);
  const int old_id = s.c.goal().id;
  s.frame_at(kMouthMoved, kOpen);  // re-aim: a new goal
  ASSERT_GT(s.c.goal().id, old_id);
  s.motion(true, false, old_id);
  EXPECT_EQ(s.c.state(), State::approaching);
  s.motion(false, true, old_id);
  EXPECT_EQ(s.c.state(), State::approaching);
  s.arrive();
  EXPECT_EQ(s.c.state(), State::pausing);
}

// ---------------------------------------------------------------------------------------------
// Safety outcomes from every state they apply to.

enum class Fault { face_lost, head_down, camera_stale, out_of_plane, head_moved, mouth_closed };

const char* name(Fault f) {
  switch (f) {
    case Fault::face_lost:
      return "face_lost";
    case Fault::head_down:
      return "head_down";
    case Fault::camera_stale:
      return "camera_stale";
    case Fault::out_of_plane:
      return "out_of_plane";
    case Fault::head_moved:
      return "head_moved";
    case Fault::mouth_closed:
      return "mouth_closed";
  }
  return "?";
}

// Feeds the fault; the step before the detecting one must not act yet.
void inject(Sim& s, Fault f) {
  const State before = s.c.state();
  switch (f) {
    case Fault::face_lost:
      s.frame(kOpen, false);
      EXPECT_EQ(s.c.state(), before) << "one frame without a face is not yet face_lost";
      s.frame(kOpen, false);
      break;
    case Fault::head_down:
      s.frame(kOpen, true, true);
      EXPECT_EQ(s.c.state(), before);
      s.frame(kOpen, true, true);
      break;
    case Fault::camera_stale:
      s.tick(0.15);
      EXPECT_EQ(s.c.state(), before);
      s.tick(0.07);  // 0.22 s > 0.2 s since the last frame
      break;
    case Fault::out_of_plane:
      s.frame_at(kMouthHigh, kOpen);
      break;
    case Fault::head_moved:
      s.frame_at(kMouthMoved, kOpen);
      break;
    case Fault::mouth_closed:
      s.frames(kClosed, 2);
      EXPECT_EQ(s.c.state(), before);
      s.frame(kClosed);
      break;
  }
}

TEST(Controller, EverySafetyFaultReachesItsOutcomeFromEveryMovingState) {
  const Fault faults[] = {Fault::face_lost,    Fault::head_down,  Fault::camera_stale,
                          Fault::out_of_plane, Fault::head_moved, Fault::mouth_closed};
  for (State st : {State::approaching, State::pausing, State::entering, State::in_mouth}) {
    for (Fault f : faults) {
      SCOPED_TRACE(std::string(to_string(st)) + " + " + name(f));
      Sim s;
      s.go_to(st);
      ASSERT_EQ(s.c.state(), st);
      const int id = s.c.goal().id;
      inject(s, f);
      ASSERT_TRUE(s.out.new_goal);
      EXPECT_GT(s.out.goal.id, id);
      const bool past_standoff = st == State::entering || st == State::in_mouth;
      if (f == Fault::head_moved && !past_standoff) {
        EXPECT_EQ(s.c.state(), State::approaching);
        EXPECT_EQ(s.out.goal.kind, MotionKind::standoff);
        EXPECT_DOUBLE_EQ(s.out.goal.tip_mm.x_mm, -40.0);  // aimed at the moved mouth
        EXPECT_DOUBLE_EQ(s.out.goal.tip_mm.y_mm, 160.0);
      } else {
        EXPECT_EQ(s.c.state(), State::retracting);
        EXPECT_EQ(s.out.goal.kind, past_standoff ? MotionKind::withdraw : MotionKind::home);
        if (past_standoff) {
          EXPECT_DOUBLE_EQ(s.out.goal.tip_mm.y_mm, 160.0);
        }
      }
    }
  }
}

TEST(Controller, FaultsWhileAtHomeOrRetractingMoveNothingNew) {
  for (State st : {State::home, State::waiting, State::retracting}) {
    for (Fault f : {Fault::face_lost, Fault::head_down, Fault::camera_stale, Fault::out_of_plane,
                    Fault::head_moved}) {
      SCOPED_TRACE(std::string(to_string(st)) + " + " + name(f));
      Sim s;
      s.go_to(st);
      inject(s, f);
      EXPECT_EQ(s.c.state(), st);
      EXPECT_FALSE(s.out.new_goal);
    }
  }
}

TEST(Controller, ServoFaultAndEstopStopWithHoldFromEveryState) {
  for (State st : {State::home, State::waiting, State::approaching, State::pausing, State::entering,
                   State::in_mouth, State::retracting}) {
    for (bool estop : {false, true}) {
      SCOPED_TRACE(std::string(to_string(st)) + (estop ? " + estop" : " + servo_fault"));
      Sim s;
      s.go_to(st);
      ASSERT_EQ(s.c.state(), st);
      if (estop) {
        s.cmd(Command::estop);
      } else {
        s.fault();
      }
      EXPECT_EQ(s.c.state(), State::stopped);
      EXPECT_TRUE(s.out.new_goal);
      EXPECT_EQ(s.out.goal.kind, MotionKind::hold);
      EXPECT_TRUE(has_transition(s.out, st, State::stopped,
                                 estop ? Trigger::cmd_estop : Trigger::servo_fault));
    }
  }
}

TEST(Controller, EstopHoldsUntilReleaseThenWithdrawsSlowlyAndParksAtHome) {
  ControllerConfig cfg = test_config();
  cfg.release_speed_mm_s = 20.0;
  Sim s(cfg);
  s.go_to(State::entering);
  s.cmd(Command::estop);
  ASSERT_EQ(s.c.state(), State::stopped);
  const int hold_id = s.c.goal().id;
  // Nothing but release does anything.
  s.frames(kClosed, 5);
  s.frames(kOpen, 5);
  s.frame(kOpen, false);
  s.frame(kOpen, false);
  s.frame_at(kMouthMoved, kOpen);
  s.tick(1.0);
  s.motion(true, false, hold_id);
  s.motion(false, true, hold_id);
  s.fault();
  for (Command c :
       {Command::start, Command::pause, Command::bite_now, Command::go_home, Command::estop}) {
    s.cmd(c);
    EXPECT_FALSE(s.out.new_goal);
    EXPECT_EQ(s.out.event_count, 0);
  }
  EXPECT_EQ(s.c.state(), State::stopped);
  EXPECT_EQ(s.c.goal().id, hold_id);

  s.cmd(Command::release);
  ASSERT_EQ(s.c.state(), State::retracting);
  EXPECT_EQ(s.out.goal.kind, MotionKind::withdraw);  // the spoon may be past the stand-off
  EXPECT_DOUBLE_EQ(s.out.goal.speed_mm_s, 20.0);
  s.arrive();
  EXPECT_EQ(s.out.goal.kind, MotionKind::home);
  EXPECT_DOUBLE_EQ(s.out.goal.speed_mm_s, 20.0);
  s.arrive();
  EXPECT_EQ(s.c.state(), State::home);  // parked: feeding needs a new start
  EXPECT_TRUE(has_transition(s.out, State::retracting, State::home, Trigger::arrived_idle));
  s.cmd(Command::start);
  EXPECT_EQ(s.c.state(), State::waiting);
}

TEST(Controller, ReleaseBeforeTheStandoffGoesStraightHome) {
  Sim s;
  s.go_to(State::approaching);
  s.cmd(Command::estop);
  s.cmd(Command::release);
  EXPECT_EQ(s.c.state(), State::retracting);
  EXPECT_EQ(s.out.goal.kind, MotionKind::home);
  EXPECT_DOUBLE_EQ(s.out.goal.speed_mm_s, 60.0);
}

TEST(Controller, EstopDuringAWithdrawWithdrawsAgainAfterRelease) {
  Sim s;
  s.go_to(State::retracting);
  s.cmd(Command::estop);
  s.cmd(Command::release);
  EXPECT_EQ(s.out.goal.kind, MotionKind::withdraw);
}

// ---------------------------------------------------------------------------------------------
// Commands.

TEST(Controller, PauseMidBiteRetractsThenIdlesAtHome) {
  for (State st : {State::approaching, State::pausing, State::entering, State::in_mouth}) {
    SCOPED_TRACE(to_string(st));
    Sim s;
    s.go_to(st);
    s.cmd(Command::pause);
    ASSERT_EQ(s.c.state(), State::retracting);
    if (s.out.goal.kind == MotionKind::withdraw) s.arrive();
    s.arrive();
    EXPECT_EQ(s.c.state(), State::home);
    s.frames(kOpen, 5);
    EXPECT_EQ(s.c.state(), State::home);
  }
}

TEST(Controller, GoHomeFromWaitingIdlesAtOnceAndStartResumes) {
  Sim s;
  s.go_to(State::waiting);
  s.cmd(Command::go_home);
  EXPECT_EQ(s.c.state(), State::home);
  EXPECT_FALSE(s.out.new_goal);
  s.cmd(Command::start);
  EXPECT_EQ(s.c.state(), State::waiting);
}

TEST(Controller, StartWhileRetractingAfterAPauseResumesFeeding) {
  Sim s;
  s.go_to(State::approaching);
  s.cmd(Command::pause);
  s.cmd(Command::start);
  s.arrive();
  EXPECT_EQ(s.c.state(), State::waiting);
}

TEST(Controller, PauseOutrankedByAFaultIsStillObeyed) {
  Sim s;
  s.go_to(State::approaching);
  s.frame(kOpen, false);
  Input in;
  in.has_frame = true;
  in.command = Command::pause;
  s.t += kDt;
  s.step(in);  // second frame without a face: face_lost wins this step
  ASSERT_EQ(s.c.state(), State::retracting);
  EXPECT_TRUE(has_transition(s.out, State::approaching, State::retracting, Trigger::face_lost));
  s.tick(0.01);
  EXPECT_TRUE(has_transition(s.out, State::retracting, State::retracting, Trigger::cmd_pause));
  s.arrive();
  EXPECT_EQ(s.c.state(), State::home);
}

// ---------------------------------------------------------------------------------------------
// Inputs without a row change nothing, state by state.

using Poke = std::function<void(Sim&)>;

struct Ignored {
  State state;
  std::vector<std::pair<const char*, Poke>> pokes;
};

Poke command(Command c) {
  return [c](Sim& s) { s.cmd(c); };
}
Poke frames_of(double opening, int n) {
  return [opening, n](Sim& s) { s.frames(opening, n); };
}

std::vector<Ignored> ignored_inputs() {
  const Poke arrived = [](Sim& s) { s.arrive(); };
  const Poke refused = [](Sim& s) { s.refuse(); };
  const Poke no_face = [](Sim& s) { s.frame(kOpen, false), s.frame(kOpen, false); };
  const Poke stale = [](Sim& s) { s.tick(0.5); };
  const Poke moved = [](Sim& s) { s.frame_at(kMouthMoved, kOpen); };
  const Poke fault = [](Sim& s) { s.fault(); };
  using C = Command;
  return {
      {State::home,
       {{"bite_now", command(C::bite_now)},
        {"pause", command(C::pause)},
        {"go_home", command(C::go_home)},
        {"release", command(C::release)},
        {"arrived", arrived},
        {"refused", refused},
        {"open", frames_of(kOpen, 5)},
        {"no_face", no_face},
        {"stale", stale}}},
      {State::waiting,
       {{"start", command(C::start)},
        {"release", command(C::release)},
        {"arrived", arrived},
        {"refused", refused},
        {"closed", frames_of(kClosed, 5)},
        {"half", frames_of(kHalf, 5)},
        {"no_face", no_face},
        {"stale", stale}}},
      {State::approaching,
       {{"start", command(C::start)},
        {"bite_now", command(C::bite_now)},
        {"release", command(C::release)},
        {"half", frames_of(kHalf, 1)}}},
      {State::pausing,
       {{"start", command(C::start)},
        {"bite_now", command(C::bite_now)},
        {"release", command(C::release)},
        {"arrived", arrived},
        {"half", frames_of(kHalf, 20)}}},
      {State::entering,
       {{"start", command(C::start)},
        {"bite_now", command(C::bite_now)},
        {"release", command(C::release)},
        {"open", frames_of(kOpen, 3)},
        {"half", frames_of(kHalf, 3)}}},
      {State::in_mouth,
       {{"start", command(C::start)},
        {"bite_now", command(C::bite_now)},
        {"release", command(C::release)},
        {"arrived", arrived},
        {"refused", refused},
        {"open", frames_of(kOpen, 5)},
        {"half", frames_of(kHalf, 5)}}},
      {State::retracting,
       {{"bite_now", command(C::bite_now)},
        {"release", command(C::release)},
        {"open", frames_of(kOpen, 5)},
        {"closed", frames_of(kClosed, 5)},
        {"no_face", no_face},
        {"stale", stale},
        {"moved", moved}}},
      {State::stopped,
       {{"start", command(C::start)},
        {"pause", command(C::pause)},
        {"bite_now", command(C::bite_now)},
        {"go_home", command(C::go_home)},
        {"estop", command(C::estop)},
        {"arrived", arrived},
        {"refused", refused},
        {"fault", fault},
        {"open", frames_of(kOpen, 5)},
        {"no_face", no_face},
        {"stale", stale},
        {"moved", moved}}},
  };
}

TEST(Controller, InputsWithoutATableRowChangeNothingInEachState) {
  for (const Ignored& case_ : ignored_inputs()) {
    for (const auto& [what, poke] : case_.pokes) {
      SCOPED_TRACE(std::string(to_string(case_.state)) + " + " + what);
      Sim s;
      s.go_to(case_.state);
      ASSERT_EQ(s.c.state(), case_.state);
      const MotionGoal goal = s.c.goal();
      const std::uint64_t before = s.c.fingerprint();
      const double t_before = s.t;
      poke(s);
      EXPECT_EQ(s.c.state(), case_.state);
      EXPECT_FALSE(s.out.new_goal);
      EXPECT_FALSE(has_event(s.out, EventKind::transition));
      EXPECT_EQ(s.c.goal().id, goal.id);
      // A command at the same instant leaves the whole dynamic state bit for bit as it was.
      if (s.t == t_before) {
        EXPECT_EQ(s.c.fingerprint(), before);
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Config.

TEST(ControllerConfig, DefaultsAreValid) { EXPECT_NO_THROW(ControllerConfig{}.validate()); }

TEST(ControllerConfig, ValidateNamesTheFieldAndItsRange) {
  struct Case {
    std::function<void(ControllerConfig&)> set;
    std::string message;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Case> cases = {
      {[](ControllerConfig& c) { c.pause_s = 20; }, "controller.pause_s = 20: must be in 0..10 s"},
      {[](ControllerConfig& c) { c.confirm_frames = 0; },
       "controller.confirm_frames = 0: must be in 1..30 frames"},
      {[](ControllerConfig& c) { c.face_lost_frames = 31; }, "controller.face_lost_frames = 31"},
      {[](ControllerConfig& c) { c.head_down_frames = 0; }, "controller.head_down_frames = 0"},
      {[](ControllerConfig& c) { c.stale_frame_s = 0.01; },
       "controller.stale_frame_s = 0.01: must be in 0.02..2 s"},
      {[nan](ControllerConfig& c) { c.open_on = nan; },
       "controller.open_on = nan: must be in 0..1"},
      {[](ControllerConfig& c) { c.open_off = 0.25; },
       "controller.open_off = 0.25: must be below controller.open_on = 0.2"},
      {[](ControllerConfig& c) { c.baseline_s = 31; },
       "controller.baseline_s = 31: must be in 0..30 s"},
      {[](ControllerConfig& c) { c.baseline_min_span = -0.1; }, "controller.baseline_min_span"},
      {[](ControllerConfig& c) { c.baseline_on_frac = 1.5; }, "controller.baseline_on_frac = 1.5"},
      {[](ControllerConfig& c) { c.baseline_off_frac = 0.6; },
       "controller.baseline_off_frac = 0.6: must be below controller.baseline_on_frac = 0.5"},
      {[](ControllerConfig& c) { c.standoff_mm = 5; },
       "controller.standoff_mm = 5: must be in 10..150 mm"},
      {[](ControllerConfig& c) { c.entry_depth_mm = 31; },
       "controller.entry_depth_mm = 31: must be in 0..30 mm"},
      {[](ControllerConfig& c) { c.approach_speed_mm_s = 500; },
       "controller.approach_speed_mm_s = 500: must be in 10..400 mm/s"},
      {[](ControllerConfig& c) { c.entry_speed_mm_s = 101; },
       "controller.entry_speed_mm_s = 101: must be in 5..100 mm/s"},
      {[](ControllerConfig& c) { c.approach_speed_mm_s = 30, c.entry_speed_mm_s = 40; },
       "controller.entry_speed_mm_s = 40: must be at most controller.approach_speed_mm_s = 30"},
      {[](ControllerConfig& c) { c.head_move_limit_mm = 1; },
       "controller.head_move_limit_mm = 1: must be in 5..200 mm"},
      {[](ControllerConfig& c) { c.release_speed_mm_s = 0; },
       "controller.release_speed_mm_s = 0: must be in 5..400 mm/s"},
  };
  for (const Case& k : cases) {
    ControllerConfig c;
    k.set(c);
    try {
      c.validate();
      ADD_FAILURE() << "no error for " << k.message;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(k.message), std::string::npos)
          << e.what() << " should contain " << k.message;
    }
    EXPECT_THROW((Controller{c, arm::Arm{}}), ConfigError);
  }
}

// ---------------------------------------------------------------------------------------------
// The table and its diagram.

std::set<State> table_reachable() {
  std::set<State> seen{State::home};
  for (bool grew = true; grew;) {
    grew = false;
    for (const Transition& r : transition_table()) {
      if (seen.count(r.from) != 0 && seen.insert(r.to).second) grew = true;
    }
  }
  return seen;
}

TEST(TransitionTable, EveryStateIsReachableAndEveryPairUnique) {
  EXPECT_EQ(table_reachable().size(), static_cast<std::size_t>(kStateCount));
  std::set<std::pair<State, Trigger>> pairs;
  for (const Transition& r : transition_table()) {
    EXPECT_TRUE(pairs.insert({r.from, r.trigger}).second)
        << to_string(r.from) << " " << to_string(r.trigger);
    EXPECT_NE(r.trigger, Trigger::none);
  }
}

TEST(TransitionTable, EstopAndServoFaultHoldFromEveryStateAndStoppedOnlyReleases) {
  for (int i = 0; i < kStateCount; ++i) {
    const auto s = static_cast<State>(i);
    for (const Transition& r : transition_table()) {
      if (r.from == State::stopped) {
        EXPECT_EQ(r.trigger, Trigger::cmd_release);
        continue;
      }
      if (r.trigger == Trigger::cmd_estop || r.trigger == Trigger::servo_fault) {
        EXPECT_EQ(r.to, State::stopped);
        EXPECT_EQ(r.outcome, Outcome::hold);
      }
    }
    if (s == State::stopped) continue;
    int stops = 0;
    for (const Transition& r : transition_table()) {
      if (r.from == s && (r.trigger == Trigger::cmd_estop || r.trigger == Trigger::servo_fault)) {
        ++stops;
      }
    }
    EXPECT_EQ(stops, 2) << to_string(s);
  }
}

TEST(TransitionTable, NamesAreTheEnumeratorNames) {
  EXPECT_EQ(to_string(State::in_mouth), "in_mouth");
  EXPECT_EQ(to_string(State::stopped), "stopped");
  EXPECT_EQ(to_string(Command::go_home), "go_home");
  EXPECT_EQ(to_string(Command::bite_now), "bite_now");
  EXPECT_EQ(to_string(MotionKind::withdraw), "withdraw");
  EXPECT_EQ(to_string(MotionKind::standoff), "standoff");
  EXPECT_EQ(to_string(Trigger::mouth_closed_confirmed), "mouth_closed_confirmed");
  EXPECT_EQ(to_string(Trigger::arrived_idle), "arrived_idle");
  EXPECT_EQ(to_string(Trigger::cmd_home), "cmd_home");
  EXPECT_EQ(to_string(Trigger::camera_stale), "camera_stale");
  EXPECT_EQ(to_string(Outcome::back_to_standoff), "back_to_standoff");
  EXPECT_EQ(to_string(Outcome::stay), "stay");
  std::set<std::string_view> names;
  for (int i = 0; i < kTriggerCount; ++i) names.insert(to_string(static_cast<Trigger>(i)));
  EXPECT_EQ(names.size(), static_cast<std::size_t>(kTriggerCount));
  EXPECT_EQ(names.count("unknown"), 0u);
  std::set<std::string_view> states;
  for (int i = 0; i < kStateCount; ++i) states.insert(to_string(static_cast<State>(i)));
  EXPECT_EQ(states.size(), static_cast<std::size_t>(kStateCount));
}

TEST(TransitionTable, MermaidDiagramHasOneEdgePerRow) {
  const std::string d = mermaid_diagram();
  EXPECT_EQ(d.rfind("stateDiagram-v2\n", 0), 0u);
  EXPECT_EQ(static_cast<std::size_t>(std::count(d.begin(), d.end(), '\n')),
            transition_table().size() + 2);
  EXPECT_NE(d.find("    pausing --> entering : pause_elapsed / enter\n"), std::string::npos);
  EXPECT_EQ(d, mermaid_diagram());
}

TEST(TransitionTable, DocsCarryTheExactMermaidDiagram) {
  std::ifstream f(MEALASSIST_SOURCE_DIR "/docs/controller.md");
  ASSERT_TRUE(f) << "docs/controller.md missing";
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string doc = ss.str();
  EXPECT_NE(doc.find("```mermaid\n" + mermaid_diagram() + "```\n"), std::string::npos)
      << "docs/controller.md must carry mermaid_diagram() in a ```mermaid block:\n"
      << mermaid_diagram();
}

// ---------------------------------------------------------------------------------------------
// Exhaustive exploration.

enum class In : std::uint8_t {
  open,
  closed,
  half,
  no_face,
  head_down,
  moved,
  out_of_plane,
  tick_pause,
  tick_stale,
  arrived,
  refused,
  servo_fault,
  start,
  pause,
  bite_now,
  go_home,
  estop,
  release,
  count
};

constexpr int kExploreDepth = 18;

ControllerConfig explore_config() {
  ControllerConfig c;
  c.confirm_frames = 3;
  c.face_lost_frames = 2;
  c.head_down_frames = 2;
  c.baseline_s = 0.0;
  c.pause_s = 0.125;
  c.stale_frame_s = 0.5;
  return c;
}

// What the test itself knows about the path so far (independent of the controller).
struct Oracle {
  int open_streak = 0;  // consecutive open frames with a face (capped)
  int no_face_streak = 0;
  int head_down_streak = 0;
  int pos = 0;          // which of the two mouth positions the person is at
  bool halted = false;  // e-stopped or servo-faulted, not yet released
  std::uint64_t key() const {
    return static_cast<std::uint64_t>(open_streak) |
           static_cast<std::uint64_t>(no_face_streak) << 4 |
           static_cast<std::uint64_t>(head_down_streak) << 8 |
           static_cast<std::uint64_t>(pos) << 12 | static_cast<std::uint64_t>(halted) << 13;
  }
};

struct Node {
  Controller c;
  Oracle o;
  double t = 0.0;
};

const CameraPointMm kPositions[2] = {kMouth, kMouthMoved};

Input make_input(const Node& n, In in, Oracle& o) {
  Input x;
  const auto frame = [&](double opening, bool face, bool head_down, CameraPointMm m) {
    x.has_frame = true;
    x.frame.face = face;
    x.frame.head_down = head_down;
    x.frame.mouth_valid = face;
    x.frame.mouth_cam_mm = m;
    x.frame.opening = opening;
    const bool open = face && opening > 0.20;
    o.open_streak = open ? std::min(o.open_streak + 1, 3) : 0;
    o.no_face_streak = face ? 0 : std::min(o.no_face_streak + 1, 2);
    o.head_down_streak = head_down ? std::min(o.head_down_streak + 1, 2) : 0;
  };
  const CameraPointMm here = kPositions[o.pos];
  double dt = kDt;
  switch (in) {
    case In::open:
      frame(kOpen, true, false, here);
      break;
    case In::closed:
      frame(kClosed, true, false, here);
      break;
    case In::half:
      frame(kHalf, true, false, here);
      break;
    case In::no_face:
      frame(kOpen, false, false, here);
      break;
    case In::head_down:
      frame(kOpen, true, true, here);
      break;
    case In::moved:
      o.pos = 1 - o.pos;
      frame(kOpen, true, false, kPositions[o.pos]);
      break;
    case In::out_of_plane:
      frame(kOpen, true, false, {here.x_mm, 30.0, here.z_mm});
      break;
    case In::tick_pause:
      dt = 0.1875;
      break;
    case In::tick_stale:
      dt = 0.5625;
      break;
    case In::arrived:
      x.motion = {n.c.goal().id, true, false, arm::Refusal::none};
      break;
    case In::refused:
      x.motion = {n.c.goal().id, false, true, arm::Refusal::singular};
      break;
    case In::servo_fault:
      x.servo_fault = true;
      break;
    case In::start:
      x.command = Command::start;
      break;
    case In::pause:
      x.command = Command::pause;
      break;
    case In::bite_now:
      x.command = Command::bite_now;
      break;
    case In::go_home:
      x.command = Command::go_home;
      break;
    case In::estop:
      x.command = Command::estop;
      break;
    case In::release:
      x.command = Command::release;
      break;
    case In::count:
      break;
  }
  x.t_s = n.t + dt;
  x.frame.t_s = x.t_s;
  return x;
}

bool moving_state(State s) {
  return s == State::approaching || s == State::pausing || s == State::entering ||
         s == State::in_mouth;
}

const Transition* row_of(State from, Trigger t) {
  for (const Transition& r : transition_table()) {
    if (r.from == from && r.trigger == t) return &r;
  }
  return nullptr;
}

// The goal a row's outcome must produce in the same step.
void check_outcome(const Transition& r, const Output& out) {
  switch (r.outcome) {
    case Outcome::retract:
      ASSERT_TRUE(out.new_goal);
      ASSERT_TRUE(out.goal.kind == MotionKind::withdraw || out.goal.kind == MotionKind::home);
      if (r.from == State::entering || r.from == State::in_mouth) {
        ASSERT_EQ(out.goal.kind, MotionKind::withdraw);
      }
      break;
    case Outcome::hold:
      ASSERT_TRUE(out.new_goal && out.goal.kind == MotionKind::hold);
      break;
    case Outcome::approach:
    case Outcome::back_to_standoff:
      ASSERT_TRUE(out.new_goal && out.goal.kind == MotionKind::standoff);
      break;
    case Outcome::enter:
      ASSERT_TRUE(out.new_goal && out.goal.kind == MotionKind::enter);
      break;
    case Outcome::none:
    case Outcome::stay:
      ASSERT_FALSE(out.new_goal);
      break;
  }
}

void check_events(const Controller& before, const Output& out) {
  ASSERT_LE(out.event_count, kMaxEventsPerStep);
  int transitions = 0;
  for (const Event& e : out.event_list()) {
    if (e.kind != EventKind::transition) continue;
    ++transitions;
    ASSERT_EQ(e.from, before.state());
    const Transition* r = row_of(e.from, e.trigger);
    ASSERT_NE(r, nullptr) << to_string(e.from) << " " << to_string(e.trigger);
    ASSERT_EQ(r->to, e.to);
    ASSERT_EQ(out.state, e.to) << "fault " << to_string(e.trigger) << " outcome in the same step";
    check_outcome(*r, out);
  }
  ASSERT_LE(transitions, 1);
  if (transitions == 0) {
    ASSERT_FALSE(out.new_goal);
  }
  if (transitions == 0) {
    ASSERT_EQ(out.state, before.state());
  }
}

// Outcomes the oracle can tell from the input alone, in the step that shows the fault.
void check_fault_outcomes(State before, In in, const Oracle& o, const Output& out) {
  if (in == In::servo_fault || in == In::estop) {
    ASSERT_EQ(out.state, State::stopped);
    if (before != State::stopped) {
      ASSERT_TRUE(out.new_goal && out.goal.kind == MotionKind::hold);
    }
    return;
  }
  if (!moving_state(before)) return;
  const bool past = before == State::entering || before == State::in_mouth;
  const bool retract_fault = in == In::tick_stale || in == In::out_of_plane ||
                             (in == In::no_face && o.no_face_streak >= 2) ||
                             (in == In::head_down && o.head_down_streak >= 2) ||
                             (in == In::moved && past) ||
                             // pause_elapsed outranks commands; the pause then acts next step
                             ((in == In::pause || in == In::go_home) && before != State::pausing);
  if (retract_fault) {
    ASSERT_EQ(out.state, State::retracting) << "input " << static_cast<int>(in);
    ASSERT_EQ(out.goal.kind, past ? MotionKind::withdraw : MotionKind::home);
  }
  if (in == In::moved && !past) {
    ASSERT_EQ(out.state, State::approaching);
    ASSERT_TRUE(out.new_goal && out.goal.kind == MotionKind::standoff);
  }
  if (in == In::refused && before != State::in_mouth) {
    ASSERT_EQ(out.state, State::retracting);
  }
}

// Breadth first: every distinct (controller, oracle) state is expanded once, at the depth it is
// first reached; every input is applied to it and every step checked.
struct Explorer {
  arm::Arm arm;
  std::set<State> reachable = table_reachable();
  std::unordered_set<std::uint64_t> seen;
  std::uint64_t steps = 0;
  std::uint64_t enters = 0;
  std::uint64_t bites = 0;
  std::set<State> states_visited;

  static std::uint64_t key(const Node& n) {
    return n.c.fingerprint() * 0x9E3779B97F4A7C15ull ^ n.o.key();
  }

  void check_step(const Node& parent, In in, const Node& child, const Output& out) {
    const Controller& before = parent.c;
    check_events(before, out);
    ASSERT_EQ(child.c.state(), out.state);
    ASSERT_EQ(reachable.count(out.state), 1u);
    if (out.new_goal) {
      ASSERT_GT(out.goal.id, before.goal().id);
      ASSERT_TRUE(before.state() != State::stopped || in == In::release)
          << "a goal from stopped without release";
      ASSERT_FALSE(parent.o.halted && in != In::release) << "moved after an e-stop";
      if (out.goal.kind == MotionKind::enter) {
        ASSERT_GE(child.o.open_streak, 3) << "entered without an open mouth for 3 frames";
      }
      if (out.goal.kind == MotionKind::standoff || out.goal.kind == MotionKind::enter ||
          out.goal.kind == MotionKind::withdraw) {
        ASSERT_TRUE(arm.solve_planar(out.goal.tip_mm).ok());
      }
    }
    if (parent.o.halted && in != In::release) {
      ASSERT_EQ(out.state, State::stopped);
    }
    check_fault_outcomes(before.state(), in, child.o, out);
  }

  // Applies one input; returns false (with a failure recorded) when a check fails.
  bool expand(const Node& n, In in, int depth, std::vector<Node>& next) {
    Node child = n;
    const Input x = make_input(n, in, child.o);
    const Output out = child.c.step(x);
    child.t = x.t_s;
    if (in == In::release) child.o.halted = false;
    if (out.state == State::stopped) child.o.halted = true;
    ++steps;
    if (out.new_goal && out.goal.kind == MotionKind::enter) ++enters;
    if (has_event(out, EventKind::bite_done)) ++bites;
    states_visited.insert(out.state);
    check_step(n, in, child, out);
    if (::testing::Test::HasFatalFailure()) {
      ADD_FAILURE() << "at depth " << depth + 1 << ", input " << static_cast<int>(in)
                    << ", from state " << to_string(n.c.state());
      return false;
    }
    if (seen.insert(key(child)).second) next.push_back(std::move(child));
    return true;
  }

  // Returns the number of states first reached at each depth.
  std::vector<std::size_t> run(const Node& root, int max_depth) {
    std::vector<std::size_t> per_depth{1};
    std::vector<Node> level{root};
    seen.insert(key(root));
    for (int depth = 0; depth < max_depth && !level.empty(); ++depth) {
      std::vector<Node> next;
      for (const Node& n : level) {
        for (int i = 0; i < static_cast<int>(In::count); ++i) {
          if (!expand(n, static_cast<In>(i), depth, next)) return per_depth;
        }
      }
      per_depth.push_back(next.size());
      level = std::move(next);
    }
    return per_depth;
  }
};

TEST(ControllerExhaustive, NoPathEntersWithoutOpenMouthMovesAfterEstopOrMissesAFaultOutcome) {
  const auto t0 = std::chrono::steady_clock::now();
  Explorer ex;
  const Node root{Controller(explore_config(), arm::Arm{}), Oracle{}, 0.0};
  const std::vector<std::size_t> per_depth = ex.run(root, kExploreDepth);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::string levels;
  for (std::size_t n : per_depth) levels += " " + std::to_string(n);
  std::printf(
      "[ exhaustive ] depth %d: %zu distinct states (new per depth:%s), %llu steps, "
      "%llu entries, %llu bites completed, %.2f s\n",
      kExploreDepth, ex.seen.size(), levels.c_str(), static_cast<unsigned long long>(ex.steps),
      static_cast<unsigned long long>(ex.enters), static_cast<unsigned long long>(ex.bites), s);
  EXPECT_EQ(ex.states_visited, ex.reachable);  // every state the table reaches is visited
  EXPECT_GT(ex.enters, 0u);                    // the depth covers entering
  EXPECT_GT(ex.bites, 0u);                     // ... and a full bite
}

}  // namespace
}  // namespace mealassist::control
