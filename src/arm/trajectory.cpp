#include "mealassist/arm/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "mealassist/common/error.hpp"

namespace mealassist::arm {

namespace {
constexpr double kPeakVelocityFactor = 1.875;                 // max s'(tau)
const double kPeakAccelFactor = 10.0 / std::sqrt(3.0);        // max |s''(tau)|
}  // namespace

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
  const double periods = duration * limits.rate_hz;
  if (periods > 1e8) {
    throw ConfigError("arm: a move would take " + std::to_string(duration) +
                      " s under these motion limits; they are far too low");
  }
  int ticks = static_cast<int>(std::ceil(periods - 1e-9));
  ticks = std::max(ticks, 1);
  const double rounded = static_cast<double>(ticks) / limits.rate_hz;
  plan.trajectory = JointTrajectoryBuilder::make(start, goal, rounded, limits.rate_hz, ticks,
                                                 arm.config().servos);
  return plan;
}

TrajectorySample JointTrajectory::sample(double t_s) const {
  TrajectorySample out;
  if (!valid_) return out;
  const double t = (t_s > 0.0) ? std::min(t_s, duration_s_) : 0.0;  // NaN -> 0
  out.t_s = t;
  if (t <= 0.0 || t >= duration_s_) {
    out.angles = (t <= 0.0) ? start_ : goal_;
  } else {
    const double tau = t / duration_s_;
    const double tau2 = tau * tau;
    const double tau3 = tau2 * tau;
    const double s = tau3 * (10.0 + tau * (-15.0 + 6.0 * tau));
    const double ds = 30.0 * tau2 * (1.0 - tau) * (1.0 - tau) / duration_s_;
    const double dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (duration_s_ * duration_s_);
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
