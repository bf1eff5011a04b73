#include "mealassist/control/motion.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "mealassist/common/error.hpp"

namespace mealassist::control {

namespace {
constexpr double kPeakSpeedFactor = 1.875;  // peak / mean speed of a minimum-jerk move

double distance(const arm::PlanarPointMm& a, const arm::PlanarPointMm& b) {
  return std::hypot(a.x_mm - b.x_mm, a.y_mm - b.y_mm);
}
}  // namespace

MotionExecutor::MotionExecutor(const arm::Arm& arm, const MotionConfig& config,
                               const arm::JointAngles& start)
    : arm_(arm), config_(config), commanded_(start) {
  arm::validate(config_.limits);
  const arm::JointTarget home = arm_.solve_planar(config_.home_tip_mm);
  if (!home.ok()) {
    throw ConfigError("arm.home_x_mm / arm.home_y_mm: the home tip (" +
                      std::to_string(config_.home_tip_mm.x_mm) + ", " +
                      std::to_string(config_.home_tip_mm.y_mm) + ") mm cannot be reached (" +
                      arm::to_string(home.reason) + ")");
  }
  home_ = home.angles;
}

arm::PlanarPointMm MotionExecutor::commanded_tip() const { return arm_.forward(commanded_).tip; }

arm::MotionLimits MotionExecutor::limits_for(double distance_mm, double speed_mm_s) const {
  arm::MotionLimits l = config_.limits;
  if (speed_mm_s > 0.0 && std::isfinite(speed_mm_s))
    l.min_duration_s = std::max(l.min_duration_s, kPeakSpeedFactor * distance_mm / speed_mm_s);
  // Short moves need not take the thesis's 0.8 s: keep the tip speed limit as the bound.
  if (distance_mm < 20.0 && speed_mm_s > 0.0)
    l.min_duration_s = std::max(0.2, kPeakSpeedFactor * distance_mm / speed_mm_s);
  return l;
}

arm::JointState MotionExecutor::state_at(double t_s) const {
  arm::JointState s;
  s.angles = commanded_;
  if (kind_ == Kind::joint) {
    const arm::TrajectorySample x = joint_.sample(t_s - t0_s_);
    s.angles = x.angles;
    s.velocity_rad_s = x.velocity_rad_s;
    s.acceleration_rad_s2 = x.acceleration_rad_s2;
  }
  // A line move is replaced from rest at its current point (its speed is the slow entry speed).
  return s;
}

MotionStatus MotionExecutor::start(const MotionGoal& goal, double t_s) {
  status_ = MotionStatus{goal.id, false, false, arm::Refusal::none};
  const arm::JointState now = state_at(t_s);
  commanded_ = now.angles;
  holding_ = false;
  then_move_ = false;
  switch (goal.kind) {
    case MotionKind::none:
    case MotionKind::hold:
      kind_ = Kind::idle;
      holding_ = true;
      return status_;
    case MotionKind::home:
    case MotionKind::standoff: {
      arm::JointAngles target = home_;
      if (goal.kind == MotionKind::standoff) {
        const arm::JointTarget j = arm_.solve_planar(goal.tip_mm);
        if (!j.ok()) return hold_refused(j.reason);
        target = j.angles;
      }
      return start_joint(now, target, goal.speed_mm_s, t_s);
    }
    case MotionKind::enter:
    case MotionKind::withdraw: {
      const arm::PlanarPointMm from = arm_.forward(now.angles).tip;
      const double d = distance(from, goal.tip_mm);
      const arm::LinePlan plan =
          plan_line_move(arm_, from, goal.tip_mm, limits_for(d, goal.speed_mm_s));
      if (!plan.ok()) return hold_refused(plan.reason);
      line_ = plan.trajectory;
      kind_ = Kind::line;
      break;
    }
  }
  t0_s_ = t_s;
  return status_;
}

const MotionStatus& MotionExecutor::hold_refused(arm::Refusal r) {
  kind_ = Kind::idle;
  holding_ = true;
  then_move_ = false;
  status_.refused = true;
  status_.refusal = r;
  return status_;
}

arm::JointPlan MotionExecutor::plan_to(const arm::JointState& from, const arm::JointAngles& target,
                                       double speed_mm_s) const {
  const double d = distance(arm_.forward(from.angles).tip, arm_.forward(target).tip);
  return plan_joint_move(arm_, from, target, limits_for(d, speed_mm_s));
}

bool MotionExecutor::plan_from_rest(const arm::JointAngles& target, double speed_mm_s) {
  const arm::JointPlan plan = plan_to(arm::JointState{commanded_, {}, {}}, target, speed_mm_s);
  if (!plan.ok()) {
    hold_refused(plan.reason);
    return false;
  }
  joint_ = plan.trajectory;
  kind_ = Kind::joint;
  return true;
}

MotionStatus MotionExecutor::start_joint(const arm::JointState& now, const arm::JointAngles& target,
                                         double speed_mm_s, double t_s) {
  const arm::JointPlan plan = plan_to(now, target, speed_mm_s);
  if (plan.ok()) {
    joint_ = plan.trajectory;
    kind_ = Kind::joint;
    t0_s_ = t_s;
    return status_;
  }
  // From a moving state a joint may be unable to reach the goal without swinging past a limit
  // (it moves fast toward one): stop first, then go from rest. The stop is the shortest the
  // limits allow, or the move under way when that stop would carry a joint past the move's
  // own goal or cannot be planned itself (that move was checked and ends at rest).
  const bool range =
      plan.reason == arm::Refusal::joint_limit || plan.reason == arm::Refusal::outside_safe_counts;
  if (!range || plan.at_goal || kind_ != Kind::joint) return hold_refused(plan.reason);
  const arm::JointPlan stop = plan_stop(arm_, now, config_.limits);
  bool passes = !stop.ok();
  for (int i = 0; i < arm::kJointCount && !passes; ++i) {
    const double v = now.velocity_rad_s[static_cast<std::size_t>(i)];
    passes = v * (stop.trajectory.goal()[i] - joint_.goal()[i]) > 0.0;
  }
  if (!passes) {
    joint_ = stop.trajectory;
    t0_s_ = t_s;
  }
  then_move_ = true;
  then_target_ = target;
  then_speed_mm_s_ = speed_mm_s;
  status_.stop_first = true;
  return status_;
}

MotionTick MotionExecutor::tick(double t_s) {
  MotionTick out;
  out.angles = commanded_;
  if (kind_ == Kind::idle || holding_) return out;
  const double t = t_s - t0_s_;
  const arm::TrajectorySample s = (kind_ == Kind::joint) ? joint_.sample(t) : line_.sample(t);
  const double duration = (kind_ == Kind::joint) ? joint_.duration_s() : line_.duration_s();
  if (s.reason != arm::Refusal::none) {  // never after a successful plan: hold the last command
    hold_refused(s.reason);
    return out;
  }
  const arm::JointTarget checked = arm_.check(s.angles);
  if (!checked.ok()) {
    hold_refused(checked.reason);
    return out;
  }
  commanded_ = s.angles;
  out.send = true;
  out.counts = checked.counts;
  out.angles = s.angles;
  out.moving = t < duration;
  if (t >= duration && then_move_) {
    // The stop has ended at rest on a checked pose: now the move from rest.
    then_move_ = false;
    out.moving = plan_from_rest(then_target_, then_speed_mm_s_);
    t0_s_ = t_s;
  } else if (t >= duration) {
    status_.arrived = true;
    kind_ = Kind::idle;
  }
  return out;
}

}  // namespace mealassist::control
