// Smooth joint-space motion (SPEC 5 "Motion"): minimum-jerk profiles within per-joint speed and
// acceleration limits, sampled at a fixed command rate. Pure: time is a parameter, sample(t)
// is a function of t alone.
//
// Minimum-jerk: q(t) = q0 + (q1 - q0) s(tau), s = 10 tau^3 - 15 tau^4 + 6 tau^5, tau = t / T.
// Peak |dq/dt| = 1.875 |dq| / T and peak |d2q/dt2| = (10 / sqrt 3) |dq| / T^2, so
//   T = max(min_duration_s, 1.875 |dq| / v_max, sqrt(5.7735 |dq| / a_max)) over the joints,
// rounded up to a whole number of command periods (so the last sample is exactly the goal).
// Velocity and acceleration are zero at both ends. Each joint moves monotonically from its
// start to its goal, so when both ends pass Arm::check every sample does too.
#pragma once

#include <array>

#include "mealassist/arm/arm.hpp"

namespace mealassist::arm {

/// KRS-6003HV no-load speed: 0.22 s per 60 deg = 4.76 rad/s (at its rated supply).
inline constexpr double kKrsNoLoadSpeedRadS = (kPi / 3.0) / 0.22;
/// Default derating of that speed: 50 % (spoon and links as load, supply sag, the servo's own
/// position loop lagging a streamed setpoint, and a spoon moving near a face).
inline constexpr double kDefaultSpeedDerating = 0.5;
/// Default acceleration limit, rad/s^2: the derated top speed in 0.2 s (the datasheet gives
/// no acceleration figure; this is our assumption).
inline constexpr double kDefaultMaxAccelRadS2 = kKrsNoLoadSpeedRadS * kDefaultSpeedDerating / 0.2;

/// Per-joint limits and timing of a move.
struct MotionLimits {
  std::array<double, kJointCount> max_velocity_rad_s{
      kKrsNoLoadSpeedRadS * kDefaultSpeedDerating, kKrsNoLoadSpeedRadS* kDefaultSpeedDerating,
      kKrsNoLoadSpeedRadS* kDefaultSpeedDerating};  // 2.38 rad/s = 136 deg/s
  std::array<double, kJointCount> max_acceleration_rad_s2{
      kDefaultMaxAccelRadS2, kDefaultMaxAccelRadS2, kDefaultMaxAccelRadS2};  // 11.9 rad/s^2
  double min_duration_s = 0.8;  // the thesis's reach time; longer when the limits need it
  double rate_hz = 50.0;        // servo command rate
};

/// Throws mealassist::ConfigError when a limit is not positive and finite, min_duration_s is
/// negative or not finite, or rate_hz is outside (0, 1000].
void validate(const MotionLimits& limits);

/// One command tick: where the joints are at t, how fast, and the counts to send.
/// reason is none except for a LineTrajectory sample whose IK failed (never seen after a
/// successful plan; then hold the previous command).
struct TrajectorySample {
  Refusal reason = Refusal::none;
  double t_s = 0.0;
  JointAngles angles;
  std::array<double, kJointCount> velocity_rad_s{};
  std::array<double, kJointCount> acceleration_rad_s2{};
  ServoCounts counts;
};

/// A joint state: angles, velocities, accelerations (e.g. the current sample of a move that
/// is being replaced because the mouth moved or the controller retracts).
struct JointState {
  JointAngles angles;
  std::array<double, kJointCount> velocity_rad_s{};
  std::array<double, kJointCount> acceleration_rad_s2{};
};

/// A planned minimum-jerk move between two checked poses. Default-constructed: empty
/// (duration 0, sample_count 0). Cheap to copy.
class JointTrajectory {
 public:
  JointTrajectory() = default;

  double duration_s() const { return duration_s_; }
  double rate_hz() const { return rate_hz_; }
  /// Ticks including both ends: t = k / rate_hz for k = 0 .. sample_count() - 1.
  int sample_count() const { return valid_ ? ticks_ + 1 : 0; }
  const JointAngles& start() const { return start_; }
  const JointAngles& goal() const { return goal_; }

  /// The state at time t (s since the start); t <= 0 gives the start, t >= duration the goal,
  /// both exactly. NaN is treated as 0.
  TrajectorySample sample(double t_s) const;
  /// The k-th command tick (k clamped to 0 .. sample_count() - 1).
  TrajectorySample sample_at(int k) const;

 private:
  friend struct JointTrajectoryBuilder;
  bool valid_ = false;
  bool from_rest_ = true;  // else: quintic coefficients in normalised time tau = t / T
  std::array<std::array<double, 6>, kJointCount> coeff_{};
  std::array<double, kJointCount> start_velocity_{};
  std::array<double, kJointCount> start_acceleration_{};
  JointAngles start_;
  JointAngles goal_;
  double duration_s_ = 0.0;
  double rate_hz_ = 50.0;
  int ticks_ = 0;
  std::array<ServoJointMap, kJointCount> servos_{};
};

/// Result of planning: reason none means trajectory is ready to stream.
/// When refused, joint names the offending joint and at_goal says which end failed.
struct JointPlan {
  Refusal reason = Refusal::none;
  int joint = 0;
  bool at_goal = false;
  JointTrajectory trajectory;
  bool ok() const { return reason == Refusal::none; }
};

/// Plan a minimum-jerk move from start to goal. Both ends are checked with arm.check first
/// (finite, joint limits, safe counts). Throws ConfigError when validate(limits) does.
JointPlan plan_joint_move(const Arm& arm, const JointAngles& start, const JointAngles& goal,
                          const MotionLimits& limits = MotionLimits{});

/// Plan a move from a moving state to rest at goal (replanning mid-move without a jump in
/// velocity or acceleration). Each joint follows the quintic with the start's angle, velocity
/// and acceleration and the goal's angle with zero velocity and acceleration; the duration is
/// the shortest whole number of ticks, at least min_duration_s, for which every joint's peak
/// velocity and acceleration over the whole move (found exactly from the polynomial's
/// critical points, not by sampling) are within the limits AND its whole swept range
/// (overshoot included) lies inside the joint limits and the safe counts. From rest this is
/// exactly the rest-to-rest plan above. Refusals: the start or goal fails arm.check; the
/// start's velocity / acceleration is over the limits (state_over_limit, with joint); no
/// duration up to 60 s keeps a joint inside its limits (joint_limit / outside_safe_counts:
/// e.g. it cannot stop before a limit it is moving toward).
JointPlan plan_joint_move(const Arm& arm, const JointState& start, const JointAngles& goal,
                          const MotionLimits& limits = MotionLimits{});

/// Plan the shortest stop of a moving state: each joint follows the quintic from the start's
/// angle, velocity and acceleration to rest at q0 + v0 T / 2 + a0 T^2 / 12 (the goal that
/// makes the quintic a quartic; from an unaccelerated start each joint slows monotonically,
/// q' = v0 (1 - tau)^2 (1 + 2 tau), and stops 0.75 v0^2 / a_max past where it was). T is the
/// shortest whole number of ticks for which every joint keeps within its velocity and
/// acceleration limits and its swept range inside the joint limits and the safe counts. For a
/// retraction that plan_joint_move refuses from a fast move toward a limit: stop, then move
/// from rest (a rest-to-rest move between two checked poses is always planned). Refusals as
/// for plan_joint_move from a moving state (the stop itself would leave the limits).
JointPlan plan_stop(const Arm& arm, const JointState& start,
                    const MotionLimits& limits = MotionLimits{});

/// A straight-line move of the spoon tip in the arm's plane, spoon kept parallel to +y (e.g.
/// the last few cm into the mouth along +y). The tip follows p(s) = (1 - s) from + s to with
/// the same minimum-jerk s(tau); joint angles come from IK at every sample; joint velocities
/// and accelerations from the Jacobian. Default-constructed: empty.
class LineTrajectory {
 public:
  LineTrajectory() = default;

  double duration_s() const { return duration_s_; }
  double rate_hz() const { return rate_hz_; }
  int sample_count() const { return valid_ ? ticks_ + 1 : 0; }
  const PlanarPointMm& start_tip() const { return from_; }
  const PlanarPointMm& goal_tip() const { return to_; }
  /// Tip position at time t (clamped to the move, NaN -> 0).
  PlanarPointMm tip_at(double t_s) const;

  TrajectorySample sample(double t_s) const;
  TrajectorySample sample_at(int k) const;

 private:
  friend struct LineTrajectoryBuilder;
  bool valid_ = false;
  Arm arm_;
  PlanarPointMm from_;
  PlanarPointMm to_;
  double duration_s_ = 0.0;
  double rate_hz_ = 50.0;
  int ticks_ = 0;
};

/// Result of planning a line: when refused, joint names the offending joint (if any) and
/// at_fraction says where along the line (0 = from, 1 = to) the first bad point lies.
struct LinePlan {
  Refusal reason = Refusal::none;
  int joint = 0;
  double at_fraction = 0.0;
  LineTrajectory trajectory;
  bool ok() const { return reason == Refusal::none; }
};

/// Plan a straight tip move. Every point of the line at check_step_mm spacing (and every
/// command tick) is solved with arm.solve_planar and must pass; the line must keep
/// |sin theta2| >= 1e-3 (else singular). The duration is the smallest whole number of ticks,
/// at least min_duration_s, for which bounds on the joint speeds and accelerations (from the
/// Jacobian along the line, with a 5 % margin) stay within the limits.
/// Throws ConfigError when validate(limits) does or check_step_mm is not in (0, 10].
LinePlan plan_line_move(const Arm& arm, const PlanarPointMm& from, const PlanarPointMm& to,
                        const MotionLimits& limits = MotionLimits{}, double check_step_mm = 0.25);

}  // namespace mealassist::arm
