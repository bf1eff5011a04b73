// The motion executor: turns the controller's goals into checked trajectories and samples
// them at the servo command rate. Pure (time is a parameter). Every sample it returns has
// passed the arm's checks (finite, joint limits, safe counts): a goal whose motion cannot be
// planned is refused, and nothing is sent for it.
#pragma once

#include "mealassist/arm/trajectory.hpp"
#include "mealassist/control/controller.hpp"

namespace mealassist::control {

/// Settings of the executor.
struct MotionConfig {
  arm::MotionLimits limits;  ///< joint speed / acceleration limits, command rate
  arm::PlanarPointMm home_tip_mm{
      -90.0, 120.0};  ///< home: the spoon tip here, arm frame (to the side, low)
};

/// One servo tick.
struct MotionTick {
  bool send = false;        ///< counts below are to be sent now
  arm::ServoCounts counts;  ///< checked counts (when send)
  arm::JointAngles angles;  ///< the commanded pose (also when not sending)
  bool moving = false;      ///< a trajectory is running
};

class MotionExecutor {
 public:
  /// `start` is the pose the arm is in now (read back from the servos). Throws ConfigError
  /// when the limits are invalid or the home tip cannot be reached.
  MotionExecutor(const arm::Arm& arm, const MotionConfig& config, const arm::JointAngles& start);

  /// Replaces the current motion with one to `goal`, starting at time t. The result is the
  /// goal's status now: refused (with the arm's reason) when it cannot be planned; then the
  /// arm holds where it is. A joint move (home, stand-off) that cannot be planned from the
  /// moving state because a joint would swing past a limit is made of two: the shortest stop
  /// inside the limits (arm::plan_stop; the move under way to its end instead when that stop
  /// passes the move's goal or is refused), then the move from rest (stop_first).
  MotionStatus start(const MotionGoal& goal, double t_s);
  /// The command for time t (call at the command rate; t never goes backwards).
  MotionTick tick(double t_s);
  /// Status of the latest goal (arrived once its trajectory has ended).
  const MotionStatus& status() const { return status_; }
  /// The home pose's joint angles.
  const arm::JointAngles& home() const { return home_; }
  /// The pose last commanded.
  const arm::JointAngles& commanded() const { return commanded_; }
  /// The tip of the pose last commanded, arm frame.
  arm::PlanarPointMm commanded_tip() const;

 private:
  enum class Kind : unsigned char { idle, joint, line };
  arm::JointState state_at(double t_s) const;
  arm::MotionLimits limits_for(double distance_mm, double speed_mm_s) const;
  MotionStatus start_joint(const arm::JointState& now, const arm::JointAngles& target,
                           double speed_mm_s, double t_s);
  // From `from` to rest at target, at most speed_mm_s at the tip.
  arm::JointPlan plan_to(const arm::JointState& from, const arm::JointAngles& target,
                         double speed_mm_s) const;
  bool plan_from_rest(const arm::JointAngles& target, double speed_mm_s);
  const MotionStatus& hold_refused(arm::Refusal r);  // hold where it is; the goal is refused

  arm::Arm arm_;
  MotionConfig config_;
  arm::JointAngles home_;
  arm::JointAngles commanded_;
  MotionStatus status_;
  Kind kind_ = Kind::idle;
  arm::JointTrajectory joint_;
  arm::LineTrajectory line_;
  double t0_s_ = 0.0;
  bool holding_ = false;
  bool then_move_ = false;  // a stop is running; then the move to then_target_ from rest
  arm::JointAngles then_target_;
  double then_speed_mm_s_ = 0.0;
};

}  // namespace mealassist::control
