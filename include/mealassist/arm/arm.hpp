// The arm as the controller and the servo command see it: one validated configuration, and
// target checks that either give joint angles AND safe servo counts, or say why not.
// Pure (no I/O). Every count this class produces has passed: finite -> in plane -> reachable
// -> inside joint limits -> inside the safe count range. Nothing is ever clamped silently.
#pragma once

#include <array>

#include "mealassist/arm/frames.hpp"
#include "mealassist/arm/kinematics.hpp"
#include "mealassist/arm/servo_map.hpp"
#include "mealassist/common/count_range.hpp"

namespace mealassist::arm {

/// Allowed range of one joint, rad (inclusive).
struct JointLimit {
  double min_rad = 0.0;
  double max_rad = 0.0;
};

/// Allowed servo counts (inclusive): common/count_range.hpp, the type the servo bus checks too.
using CountRange = mealassist::CountRange;

/// Everything the arm needs to turn a target into servo counts. Defaults = the thesis's arm.
struct ArmConfig {
  LinkLengthsMm links;
  CameraToArm camera_to_arm = CameraToArm::thesis();
  /// Largest |z| (height of the target off the arm's plane) accepted, mm. The planar arm
  /// cannot correct height; a 4th (vertical) axis would take z as its own target.
  double plane_tolerance_mm = 10.0;
  Elbow elbow = Elbow::positive_theta2;
  /// Defaults: link 1 stays in the front half-plane (theta1 in [0, pi]); links 2 and 3 within
  /// +-135 deg (the servo's travel about its centre).
  std::array<JointLimit, kJointCount> joint_limits{JointLimit{0.0, kPi},
                                                   JointLimit{-0.75 * kPi, 0.75 * kPi},
                                                   JointLimit{-0.75 * kPi, 0.75 * kPi}};
  std::array<ServoJointMap, kJointCount> servos = thesis_servo_maps();
  CountRange safe_counts;
};

/// Throws mealassist::ConfigError naming the field when the config is unusable: non-positive
/// or non-finite link lengths, l1 == l2 is allowed, a bad transform, a negative tolerance,
/// min > max joint limits, sign not +-1, counts_per_rad <= 0, a centre outside 3500..11500,
/// or a safe count range that is empty or not inside 3500..11500.
void validate(const ArmConfig& config);

/// The verdict on one target: when reason == none, angles and counts are set and safe.
/// joint (1..3) names the offending joint for joint_limit / outside_safe_counts, else 0.
struct JointTarget {
  Refusal reason = Refusal::none;
  int joint = 0;
  JointAngles angles;  // the IK solution (also set for joint_limit / outside_safe_counts)
  ServoCounts counts;  // set only when ok(); otherwise all 0 (never send: 0 = free in ICS)
  double out_of_plane_mm = 0.0;  // z of the target in the arm frame (camera / 3D targets)
  bool ok() const { return reason == Refusal::none; }
};

/// A validated arm. Cheap to copy; all methods are const and thread-safe.
class Arm {
 public:
  /// Throws mealassist::ConfigError when validate(config) does.
  explicit Arm(const ArmConfig& config = ArmConfig{});

  const ArmConfig& config() const { return config_; }

  /// Camera-frame target (e.g. the measured mouth): transform, plane check, IK, limits, counts.
  JointTarget solve(const CameraPointMm& target) const;
  /// Arm-frame 3D target: plane check (|z| <= plane_tolerance_mm), then as solve_planar.
  JointTarget solve(const ArmPointMm& target) const;
  /// In-plane tip target, spoon parallel to +y: IK, joint limits, safe counts.
  JointTarget solve_planar(const PlanarPointMm& tip) const;
  /// Check given joint angles (e.g. a trajectory end or a pose read back from the servos).
  JointTarget check(const JointAngles& q) const;

  /// FK of the configured links.
  ArmPose forward(const JointAngles& q) const;
  /// Joint angles the given counts stand for (pure conversion; check() them before use).
  JointAngles angles_from_counts(const ServoCounts& counts) const;
  /// The pose the arm takes at power-on, when every servo goes to 7500.
  JointAngles power_on_pose() const;

 private:
  ArmConfig config_;
};

}  // namespace mealassist::arm
