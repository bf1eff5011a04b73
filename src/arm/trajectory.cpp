#include "mealassist/arm/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "mealassist/common/error.hpp"

namespace mealassist::arm {

namespace {
constexpr double kPeakVelocityFactor = 1.875;           // max s'(tau)
const double kPeakAccelFactor = 10.0 / std::sqrt(3.0);  // max |s''(tau)|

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

// ---- quintics in normalised time: q(tau) = sum c[k] tau^k, tau in [0, 1] ----
using Quintic = std::array<double, 6>;

double q_at(const Quintic& c, double x) {
  return c[0] + x * (c[1] + x * (c[2] + x * (c[3] + x * (c[4] + x * c[5]))));
}
double d1_at(const Quintic& c, double x) {
  return c[1] + x * (2 * c[2] + x * (3 * c[3] + x * (4 * c[4] + x * 5 * c[5])));
}
double d2_at(const Quintic& c, double x) {
  return 2 * c[2] + x * (6 * c[3] + x * (12 * c[4] + x * 20 * c[5]));
}

// From (q0, v0, a0) at t = 0 to (q1, 0, 0) at t = T.
Quintic quintic_to_rest(double q0, double v0, double a0, double q1, double T) {
  const double h = q1 - q0, v = v0 * T, a = a0 * T * T;
  return {
      q0, v, 0.5 * a, 10 * h - 6 * v - 1.5 * a, -15 * h + 8 * v + 1.5 * a, 6 * h - 3 * v - 0.5 * a};
}

// Sorted breakpoints {0, roots of f in (0, 1), 1} of a function f that is monotonic between
// consecutive entries of `mono` (sorted, starting with 0 and ending with 1).
template <typename F>
std::vector<double> roots_between(const std::vector<double>& mono, F f) {
  std::vector<double> out{0.0};
  for (std::size_t i = 0; i + 1 < mono.size(); ++i) {
    double lo = mono[i], hi = mono[i + 1];
    double flo = f(lo), fhi = f(hi);
    if (flo == 0.0 && lo > 0.0) out.push_back(lo);
    if (!((flo < 0.0 && fhi > 0.0) || (flo > 0.0 && fhi < 0.0))) continue;
    for (int it = 0; it < 80 && hi - lo > 1e-16; ++it) {
      const double mid = 0.5 * (lo + hi);
      const double fm = f(mid);
      if ((fm < 0.0) == (flo < 0.0)) {
        lo = mid;
        flo = fm;
      } else {
        hi = mid;
      }
    }
    out.push_back(0.5 * (lo + hi));
  }
  out.push_back(1.0);
  return out;
}

// Exact extremes of a quintic on [0, 1]: max |q'|, max |q''| and the range of q.
struct QuinticBounds {
  double max_d1 = 0.0;
  double max_d2 = 0.0;
  double min_q = 0.0;
  double max_q = 0.0;
};
QuinticBounds bounds_of(const Quintic& c) {
  // q''' = 6 c3 + 24 c4 x + 60 c5 x^2: its roots split [0, 1] where q'' is monotonic.
  std::vector<double> b1{0.0};
  {
    const double A = 60 * c[5], B = 24 * c[4], C = 6 * c[3];
    std::vector<double> r;
    if (A != 0.0) {
      const double disc = B * B - 4 * A * C;
      if (disc >= 0.0) {
        const double sq = std::sqrt(disc);
        const double qq = -0.5 * (B + (B >= 0 ? sq : -sq));  // stable quadratic roots
        if (qq != 0.0) r.push_back(C / qq);
        r.push_back(qq / A);
      }
    } else if (B != 0.0) {
      r.push_back(-C / B);
    }
    std::sort(r.begin(), r.end());
    for (double x : r) {
      if (x > 0.0 && x < 1.0) b1.push_back(x);
    }
    b1.push_back(1.0);
  }
  QuinticBounds out;
  for (double x : b1) out.max_d2 = std::max(out.max_d2, std::fabs(d2_at(c, x)));
  const std::vector<double> b2 = roots_between(b1, [&c](double x) { return d2_at(c, x); });
  for (double x : b2) out.max_d1 = std::max(out.max_d1, std::fabs(d1_at(c, x)));
  const std::vector<double> b3 = roots_between(b2, [&c](double x) { return d1_at(c, x); });
  out.min_q = out.max_q = c[0];
  for (double x : b3) {
    const double q = q_at(c, x);
    out.min_q = std::min(out.min_q, q);
    out.max_q = std::max(out.max_q, q);
  }
  return out;
}

constexpr double kRateTolerance = 1e-9;  // relative slack on velocity / acceleration limits
constexpr double kMaxReplanSeconds = 60.0;
// quintic_fit's answer for a quintic whose speed or acceleration is over the limits (the
// planners then try a longer duration; it is never reported).
constexpr Refusal kTooFast = Refusal::state_over_limit;

// Whether joint i's quintic c over a duration T keeps within its velocity and acceleration
// limits (else kTooFast) and sweeps, overshoot included, only angles inside the joint limits
// and the safe counts (else joint_limit / outside_safe_counts). Counts are monotonic in the
// angle, so the two extremes decide.
Refusal quintic_fit(const ArmConfig& cfg, const MotionLimits& limits, int i, double T,
                    const Quintic& c) {
  const auto j = static_cast<std::size_t>(i);
  const QuinticBounds qb = bounds_of(c);
  if (qb.max_d1 / T > limits.max_velocity_rad_s[j] * (1 + kRateTolerance) ||
      qb.max_d2 / (T * T) > limits.max_acceleration_rad_s2[j] * (1 + kRateTolerance)) {
    return kTooFast;
  }
  if (qb.min_q < cfg.joint_limits[j].min_rad || qb.max_q > cfg.joint_limits[j].max_rad) {
    return Refusal::joint_limit;
  }
  const int c1 = counts_rounded(cfg.servos[j], qb.min_q);
  const int c2 = counts_rounded(cfg.servos[j], qb.max_q);
  if (std::min(c1, c2) < cfg.safe_counts.min_counts ||
      std::max(c1, c2) > cfg.safe_counts.max_counts) {
    return Refusal::outside_safe_counts;
  }
  return Refusal::none;
}

// A moving start state's checks: its pose passes arm.check, its rates are finite and within
// the limits (state_over_limit names the joint).
JointPlan check_moving_start(const Arm& arm, const JointState& start, const MotionLimits& limits) {
  JointPlan plan;
  const JointTarget a = arm.check(start.angles);
  if (!a.ok()) {
    plan.reason = a.reason;
    plan.joint = a.joint;
    return plan;
  }
  for (int i = 0; i < kJointCount; ++i) {
    const auto j = static_cast<std::size_t>(i);
    const double v = start.velocity_rad_s[j], acc = start.acceleration_rad_s2[j];
    if (!std::isfinite(v) || !std::isfinite(acc)) {
      plan.reason = Refusal::non_finite;
      plan.joint = i + 1;
      return plan;
    }
    if (std::fabs(v) > limits.max_velocity_rad_s[j] * (1 + kRateTolerance) ||
        std::fabs(acc) > limits.max_acceleration_rad_s2[j] * (1 + kRateTolerance)) {
      plan.reason = Refusal::state_over_limit;
      plan.joint = i + 1;
      return plan;
    }
  }
  return plan;
}

constexpr double kMinSinTheta2 = 1e-3;
constexpr double kLineMargin = 1.05;
// The k-th command tick of a trajectory (Joint- or LineTrajectory): k clamped to
// 0 .. sample_count() - 1, t = k / rate_hz, the last tick exactly at the duration; an empty
// sample when the trajectory is empty.
template <class Trajectory>
TrajectorySample sample_tick(const Trajectory& trajectory, int k) {
  const int last = trajectory.sample_count() - 1;
  if (last < 0) return TrajectorySample{};
  k = std::clamp(k, 0, last);
  if (k == last) return trajectory.sample(trajectory.duration_s());
  return trajectory.sample(static_cast<double>(k) / trajectory.rate_hz());
}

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
  static JointTrajectory make_quintic(const JointState& start, const JointAngles& goal,
                                      double duration_s, double rate_hz, int ticks,
                                      const std::array<ServoJointMap, kJointCount>& servos) {
    JointTrajectory t = make(start.angles, goal, duration_s, rate_hz, ticks, servos);
    t.from_rest_ = false;
    t.start_velocity_ = start.velocity_rad_s;
    t.start_acceleration_ = start.acceleration_rad_s2;
    for (int i = 0; i < kJointCount; ++i) {
      const auto j = static_cast<std::size_t>(i);
      t.coeff_[j] = quintic_to_rest(start.angles[i], start.velocity_rad_s[j],
                                    start.acceleration_rad_s2[j], goal[i], duration_s);
    }
    return t;
  }
};

namespace {
// The quintics from a moving start to rest at goal_of(joint, T): the first duration of whole
// ticks, from `first` up to 60 s, for which every joint fits (quintic_fit); else the first
// range refusal seen, with its joint.
template <typename GoalOf>
JointPlan plan_quintic(const Arm& arm, const JointState& start, const MotionLimits& limits,
                       int first, GoalOf goal_of) {
  const ArmConfig& cfg = arm.config();
  const int last = std::max(first, static_cast<int>(std::ceil(kMaxReplanSeconds * limits.rate_hz)));
  JointPlan plan;
  plan.reason = Refusal::joint_limit;
  bool blocked_seen = false;
  for (int n = first; n <= last; ++n) {
    const double T = static_cast<double>(n) / limits.rate_hz;
    JointAngles goal;
    bool ok = true;
    for (int i = 0; i < kJointCount && ok; ++i) {
      const auto j = static_cast<std::size_t>(i);
      goal[i] = goal_of(i, T);
      const Refusal r = quintic_fit(cfg, limits, i, T,
                                    quintic_to_rest(start.angles[i], start.velocity_rad_s[j],
                                                    start.acceleration_rad_s2[j], goal[i], T));
      ok = r == Refusal::none;
      if (!ok && r != kTooFast && !blocked_seen) {
        plan.reason = r;
        plan.joint = i + 1;
        blocked_seen = true;
      }
    }
    if (ok) {
      plan.reason = Refusal::none;
      plan.joint = 0;
      plan.trajectory =
          JointTrajectoryBuilder::make_quintic(start, goal, T, limits.rate_hz, n, cfg.servos);
      return plan;
    }
  }
  return plan;
}
}  // namespace

void validate(const MotionLimits& limits) {
  for (int i = 0; i < kJointCount; ++i) {
    const double v = limits.max_velocity_rad_s[static_cast<std::size_t>(i)];
    const double a = limits.max_acceleration_rad_s2[static_cast<std::size_t>(i)];
    if (!std::isfinite(v) || v <= 0.0) {
      throw ConfigError("arm: joint " + std::to_string(i + 1) +
                        " max_velocity_rad_s = " + std::to_string(v) + " must be positive");
    }
    if (!std::isfinite(a) || a <= 0.0) {
      throw ConfigError("arm: joint " + std::to_string(i + 1) +
                        " max_acceleration_rad_s2 = " + std::to_string(a) + " must be positive");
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

JointPlan plan_joint_move(const Arm& arm, const JointState& start, const JointAngles& goal,
                          const MotionLimits& limits) {
  validate(limits);
  bool at_rest = true;
  for (std::size_t j = 0; j < kJointCount; ++j) {
    at_rest = at_rest && start.velocity_rad_s[j] == 0.0 && start.acceleration_rad_s2[j] == 0.0;
  }
  if (at_rest) return plan_joint_move(arm, start.angles, goal, limits);
  JointPlan plan = check_moving_start(arm, start, limits);
  if (!plan.ok()) {
    return plan;
  }
  const JointTarget b = arm.check(goal);
  if (!b.ok()) {
    plan.reason = b.reason;
    plan.joint = b.joint;
    plan.at_goal = true;
    return plan;
  }
  const int first =
      std::max(1, static_cast<int>(std::ceil(limits.min_duration_s * limits.rate_hz - 1e-9)));
  return plan_quintic(arm, start, limits, first, [&goal](int i, double) { return goal[i]; });
}

JointPlan plan_stop(const Arm& arm, const JointState& start, const MotionLimits& limits) {
  validate(limits);
  JointPlan plan = check_moving_start(arm, start, limits);
  if (!plan.ok()) {
    return plan;
  }
  // The goal that makes the quintic's tau^5 term vanish: a joint that starts unaccelerated
  // slows to rest without turning back, q' = v (1 - tau)^2 (1 + 2 tau).
  return plan_quintic(arm, start, limits, 1, [&start](int i, double T) {
    const auto j = static_cast<std::size_t>(i);
    return start.angles[i] + start.velocity_rad_s[j] * T / 2.0 +
           start.acceleration_rad_s2[j] * T * T / 12.0;
  });
}

TrajectorySample JointTrajectory::sample(double t_s) const {
  TrajectorySample out;
  if (!valid_) return out;
  const double t = clamp_time(t_s, duration_s_);
  out.t_s = t;
  if (t <= 0.0 || t >= duration_s_) {
    out.angles = (t <= 0.0) ? start_ : goal_;
    if (t <= 0.0 && !from_rest_) {
      out.velocity_rad_s = start_velocity_;
      out.acceleration_rad_s2 = start_acceleration_;
    }
  } else if (!from_rest_) {
    const double tau = t / duration_s_;
    for (int i = 0; i < kJointCount; ++i) {
      const auto j = static_cast<std::size_t>(i);
      out.angles[i] = q_at(coeff_[j], tau);
      out.velocity_rad_s[j] = d1_at(coeff_[j], tau) / duration_s_;
      out.acceleration_rad_s2[j] = d2_at(coeff_[j], tau) / (duration_s_ * duration_s_);
    }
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

TrajectorySample JointTrajectory::sample_at(int k) const { return sample_tick(*this, k); }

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
  // Solves the point at fraction s of the line into t; false (plan holds the refusal: IK or a
  // limit, or too near the elbow singularity) when it is refused.
  const auto solve_on_line = [&](double s, JointTarget& t) {
    t = arm.solve_planar(lerp(from, to, s));
    if (!t.ok()) {
      refuse(t, s);
      return false;
    }
    if (std::fabs(std::sin(t.angles[1])) < kMinSinTheta2) {
      plan.reason = Refusal::singular;
      plan.joint = 2;
      plan.at_fraction = s;
      return false;
    }
    return true;
  };
  std::array<double, kJointCount> max_d{}, max_dd{};  // max |dq/ds|, |d2q/ds2| along the line
  for (int k = 0; k <= n; ++k) {
    const double s = static_cast<double>(k) / n;
    JointTarget t;
    if (!solve_on_line(s, t)) return plan;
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
                                             max_d[i] * kPeakAccelFactor) /
                                            acc));
  }
  const int ticks = ticks_for(duration, limits.rate_hz);
  const double rounded = static_cast<double>(ticks) / limits.rate_hz;
  LineTrajectory tr = LineTrajectoryBuilder::make(arm, from, to, rounded, limits.rate_hz, ticks);
  // Every command tick is also solved and checked (they are what the servos will get).
  for (int k = 1; k < ticks; ++k) {
    const double s = min_jerk(static_cast<double>(k) / limits.rate_hz, rounded).s;
    JointTarget t;
    if (!solve_on_line(s, t)) return plan;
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
  if (t >= duration_s_)
    sc.s = 1.0;
  else if (t > 0.0)
    sc = min_jerk(t, duration_s_);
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

TrajectorySample LineTrajectory::sample_at(int k) const { return sample_tick(*this, k); }

}  // namespace mealassist::arm
