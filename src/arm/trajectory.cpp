#include "mealassist/arm/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "mealassist/common/error.hpp"

namespace mealassist::arm {

namespace {
constexpr double kPeakVelocityFactor = 1.875;                 // max s'(tau)
const double kPeakAccelFactor = 10.0 / std::sqrt(3.0);        // max |s''(tau)|

// Minimum-jerk time scaling at t in (0, T): s, ds/dt, d2s/dt2.
struct Scaling {
  double s = 0.0;
  double ds = 0.0;
  double dds = 0.0;
};
Scaling min_jerk(double t, double T) {
  const double tau = t / T;
  const double tau2 = tau * tau;
  Scaling out;
  out.s = tau2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
  out.ds = 30.0 * tau2 * (1.0 - tau) * (1.0 - tau) / T;
  out.dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (T * T);
  return out;
}

// Clamp t into [0, T]; NaN -> 0.
double clamp_time(double t_s, double T) { return (t_s > 0.0) ? std::min(t_s, T) : 0.0; }

// Ticks (whole command periods, at least one) for a duration; throws when absurd.
int ticks_for(double duration, double rate_hz) {
  const double periods = duration * rate_hz;
  if (!(periods <= 1e8)) {
    throw ConfigError("arm: a move would take " + std::to_string(duration) +
                      " s under these motion limits; they are far too low");
  }
  return std::max(1, static_cast<int>(std::ceil(periods - 1e-9)));
}

// Joint rates for a tip velocity v and acceleration a (mm/s, mm/s^2) with the spoon held
// parallel to +y (so the tip moves like the wrist and theta3 = pi/2 - theta1 - theta2):
//   qd12 = J^-1 v,  qdd12 = J^-1 (a - h(qd)),  qd3 = -(qd1 + qd2).
// Caller guarantees sin(theta2) != 0.
void joint_rates(const LinkLengthsMm& L, const JointAngles& q, double vx, double vy, double ax,
                 double ay, std::array<double, kJointCount>& qd,
                 std::array<double, kJointCount>& qdd) {
  const double c1 = std::cos(q[0]), s1 = std::sin(q[0]);
  const double c12 = std::cos(q[0] + q[1]), s12 = std::sin(q[0] + q[1]);
  const double j11 = -L.l1_mm * s1 - L.l2_mm * s12, j12 = -L.l2_mm * s12;
  const double j21 = L.l1_mm * c1 + L.l2_mm * c12, j22 = L.l2_mm * c12;
  const double det = L.l1_mm * L.l2_mm * std::sin(q[1]);
  const double w1 = (j22 * vx - j12 * vy) / det;
  const double w2 = (-j21 * vx + j11 * vy) / det;
  const double w12 = w1 + w2;
  const double hx = -L.l1_mm * c1 * w1 * w1 - L.l2_mm * c12 * w12 * w12;
  const double hy = -L.l1_mm * s1 * w1 * w1 - L.l2_mm * s12 * w12 * w12;
  const double bx = ax - hx, by = ay - hy;
  const double a1 = (j22 * bx - j12 * by) / det;
  const double a2 = (-j21 * bx + j11 * by) / det;
  qd = {w1, w2, -w12};
  qdd = {a1, a2, -(a1 + a2)};
}

PlanarPointMm lerp(const PlanarPointMm& a, const PlanarPointMm& b, double s) {
  return {(1.0 - s) * a.x_mm + s * b.x_mm, (1.0 - s) * a.y_mm + s * b.y_mm};
}

constexpr double kMinSinTheta2 = 1e-3;
constexpr double kLineMargin = 1.05;
}  // namespace

struct LineTrajectoryBuilder {
  static LineTrajectory make(const Arm& arm, const PlanarPointMm& from, const PlanarPointMm& to,
                             double duration_s, double rate_hz, int ticks) {
    LineTrajectory t;
    t.valid_ = true;
    t.arm_ = arm;
    t.from_ = from;
    t.to_ = to;
    t.duration_s_ = duration_s;
    t.rate_hz_ = rate_hz;
    t.ticks_ = ticks;
    return t;
  }
};

struct JointTrajectoryBuilder {
  static JointTrajectory make(const JointAngles& start, const JointAngles& goal, double duration_s,
                              double rate_hz, int ticks,
                              const std::array<ServoJointMap, kJointCount>& servos) {
    JointTrajectory t;
    t.valid_ = true;
    t.start_ = start;
    t.goal_ = goal;
    t.duration_s_ = duration_s;
    t.rate_hz_ = rate_hz;
    t.ticks_ = ticks;
    t.servos_ = servos;
    return t;
  }
};

void validate(const MotionLimits& limits) {
  for (int i = 0; i < kJointCount; ++i) {
    const double v = limits.max_velocity_rad_s[static_cast<std::size_t>(i)];
    const double a = limits.max_acceleration_rad_s2[static_cast<std::size_t>(i)];
    if (!std::isfinite(v) || v <= 0.0) {
      throw ConfigError("arm: joint " + std::to_string(i + 1) + " max_velocity_rad_s = " +
                        std::to_string(v) + " must be positive");
    }
    if (!std::isfinite(a) || a <= 0.0) {
      throw ConfigError("arm: joint " + std::to_string(i + 1) + " max_acceleration_rad_s2 = " +
                        std::to_string(a) + " must be positive");
    }
  }
  if (!std::isfinite(limits.min_duration_s) || limits.min_duration_s < 0.0) {
    throw ConfigError("arm: min_duration_s = " + std::to_string(limits.min_duration_s) +
                      " must be >= 0");
  }
  if (!std::isfinite(limits.rate_hz) || limits.rate_hz <= 0.0 || limits.rate_hz > 1000.0) {
    throw ConfigError("arm: rate_hz = " + std::to_string(limits.rate_hz) +
                      " must lie in (0, 1000]");
  }
}

JointPlan plan_joint_move(const Arm& arm, const JointAngles& start, const JointAngles& goal,
                          const MotionLimits& limits) {
  validate(limits);
  JointPlan plan;
  const JointTarget a = arm.check(start);
  if (!a.ok()) {
    plan.reason = a.reason;
    plan.joint = a.joint;
    return plan;
  }
  const JointTarget b = arm.check(goal);
  if (!b.ok()) {
    plan.reason = b.reason;
    plan.joint = b.joint;
    plan.at_goal = true;
    return plan;
  }
  double duration = limits.min_duration_s;
  for (int i = 0; i < kJointCount; ++i) {
    const double d = std::fabs(goal[i] - start[i]);
    const double v = limits.max_velocity_rad_s[static_cast<std::size_t>(i)];
    const double acc = limits.max_acceleration_rad_s2[static_cast<std::size_t>(i)];
    duration = std::max(duration, kPeakVelocityFactor * d / v);
    duration = std::max(duration, std::sqrt(kPeakAccelFactor * d / acc));
  }
  // Whole command periods (at least one), rounded up so no limit is exceeded.
  const int ticks = ticks_for(duration, limits.rate_hz);
  const double rounded = static_cast<double>(ticks) / limits.rate_hz;
  plan.trajectory = JointTrajectoryBuilder::make(start, goal, rounded, limits.rate_hz, ticks,
                                                 arm.config().servos);
  return plan;
}

TrajectorySample JointTrajectory::sample(double t_s) const {
  TrajectorySample out;
  if (!valid_) return out;
  const double t = clamp_time(t_s, duration_s_);
  out.t_s = t;
  if (t <= 0.0 || t >= duration_s_) {
    out.angles = (t <= 0.0) ? start_ : goal_;
  } else {
    const auto [s, ds, dds] = min_jerk(t, duration_s_);
    for (int i = 0; i < kJointCount; ++i) {
      const std::size_t j = static_cast<std::size_t>(i);
      const double q0 = start_[i];
      const double q1 = goal_[i];
      const double dq = q1 - q0;
      // (1 - s) q0 + s q1 stays between the ends; the clamp only absorbs the last ulp.
      out.angles[i] = std::clamp((1.0 - s) * q0 + s * q1, std::min(q0, q1), std::max(q0, q1));
      out.velocity_rad_s[j] = dq * ds;
      out.acceleration_rad_s2[j] = dq * dds;
    }
  }
  for (int i = 0; i < kJointCount; ++i) {
    const std::size_t j = static_cast<std::size_t>(i);
    out.counts.counts[j] = counts_rounded(servos_[j], out.angles[i]);
  }
  return out;
}

TrajectorySample JointTrajectory::sample_at(int k) const {
  if (!valid_) return TrajectorySample{};
  k = std::clamp(k, 0, ticks_);
  if (k == ticks_) return sample(duration_s_);
  return sample(static_cast<double>(k) / rate_hz_);
}

}  // namespace mealassist::arm

namespace mealassist::arm {

LinePlan plan_line_move(const Arm& arm, const PlanarPointMm& from, const PlanarPointMm& to,
                        const MotionLimits& limits, double check_step_mm) {
  validate(limits);
  if (!std::isfinite(check_step_mm) || check_step_mm <= 0.0 || check_step_mm > 10.0) {
    throw ConfigError("arm: check_step_mm = " + std::to_string(check_step_mm) +
                      " must lie in (0, 10]");
  }
  LinePlan plan;
  auto refuse = [&plan](const JointTarget& t, double s) {
    plan.reason = t.reason;
    plan.joint = t.joint;
    plan.at_fraction = s;
  };
  const JointTarget a = arm.solve_planar(from);
  if (!a.ok()) {
    refuse(a, 0.0);
    return plan;
  }
  const JointTarget b = arm.solve_planar(to);
  if (!b.ok()) {
    refuse(b, 1.0);
    return plan;
  }
  const double dx = to.x_mm - from.x_mm, dy = to.y_mm - from.y_mm;
  const double length = std::hypot(dx, dy);
  const int n = std::max(1, static_cast<int>(std::ceil(length / check_step_mm)));
  std::array<double, kJointCount> max_d{}, max_dd{};  // max |dq/ds|, |d2q/ds2| along the line
  for (int k = 0; k <= n; ++k) {
    const double s = static_cast<double>(k) / n;
    const JointTarget t = arm.solve_planar(lerp(from, to, s));
    if (!t.ok()) {
      refuse(t, s);
      return plan;
    }
    if (std::fabs(std::sin(t.angles[1])) < kMinSinTheta2) {
      plan.reason = Refusal::singular;
      plan.joint = 2;
      plan.at_fraction = s;
      return plan;
    }
    std::array<double, kJointCount> d{}, dd{};
    joint_rates(arm.config().links, t.angles, dx, dy, 0.0, 0.0, d, dd);
    for (std::size_t i = 0; i < kJointCount; ++i) {
      max_d[i] = std::max(max_d[i], std::fabs(d[i]));
      max_dd[i] = std::max(max_dd[i], std::fabs(dd[i]));
    }
  }
  // qd = q' sd and qdd = q'' sd^2 + q' sdd, with |sd| <= 1.875 / T and |sdd| <= 5.77 / T^2.
  double duration = limits.min_duration_s;
  for (std::size_t i = 0; i < kJointCount; ++i) {
    const double v = limits.max_velocity_rad_s[i], acc = limits.max_acceleration_rad_s2[i];
    duration = std::max(duration, kLineMargin * kPeakVelocityFactor * max_d[i] / v);
    duration = std::max(duration, std::sqrt(kLineMargin *
                                            (max_dd[i] * kPeakVelocityFactor * kPeakVelocityFactor +
                                             max_d[i] * kPeakAccelFactor) / acc));
  }
  const int ticks = ticks_for(duration, limits.rate_hz);
  const double rounded = static_cast<double>(ticks) / limits.rate_hz;
  LineTrajectory tr = LineTrajectoryBuilder::make(arm, from, to, rounded, limits.rate_hz, ticks);
  // Every command tick is also solved and checked (they are what the servos will get).
  for (int k = 1; k < ticks; ++k) {
    const double s = min_jerk(static_cast<double>(k) / limits.rate_hz, rounded).s;
    const JointTarget t = arm.solve_planar(lerp(from, to, s));
    if (!t.ok()) {
      refuse(t, s);
      return plan;
    }
    if (std::fabs(std::sin(t.angles[1])) < kMinSinTheta2) {
      plan.reason = Refusal::singular;
      plan.joint = 2;
      plan.at_fraction = s;
      return plan;
    }
  }
  plan.trajectory = tr;
  return plan;
}

PlanarPointMm LineTrajectory::tip_at(double t_s) const {
  const double t = clamp_time(t_s, duration_s_);
  if (t <= 0.0) return from_;
  if (t >= duration_s_) return to_;
  return lerp(from_, to_, min_jerk(t, duration_s_).s);
}

TrajectorySample LineTrajectory::sample(double t_s) const {
  TrajectorySample out;
  if (!valid_) return out;
  const double t = clamp_time(t_s, duration_s_);
  out.t_s = t;
  Scaling sc;
  if (t >= duration_s_) sc.s = 1.0;
  else if (t > 0.0) sc = min_jerk(t, duration_s_);
  const JointTarget jt = arm_.solve_planar(lerp(from_, to_, sc.s));
  out.angles = jt.angles;
  if (!jt.ok()) {
    out.reason = jt.reason;
    return out;
  }
  out.counts = jt.counts;
  const double dx = to_.x_mm - from_.x_mm, dy = to_.y_mm - from_.y_mm;
  if (sc.ds != 0.0 || sc.dds != 0.0) {
    joint_rates(arm_.config().links, jt.angles, dx * sc.ds, dy * sc.ds, dx * sc.dds, dy * sc.dds,
                out.velocity_rad_s, out.acceleration_rad_s2);
  }
  return out;
}

TrajectorySample LineTrajectory::sample_at(int k) const {
  if (!valid_) return TrajectorySample{};
  k = std::clamp(k, 0, ticks_);
  if (k == ticks_) return sample(duration_s_);
  return sample(static_cast<double>(k) / rate_hz_);
}

}  // namespace mealassist::arm
