// Forward and inverse kinematics of the thesis's planar 3-link arm (thesis 4.2-4.11).
// Pure functions; no checks beyond reachability (limits and counts live in arm.hpp).
//
// Joint angles (rad, counter-clockwise positive seen from +z, i.e. the usual x-to-y sense):
//   theta1: link 1 from the arm's +x axis; theta2: link 2 relative to link 1;
//   theta3: link 3 relative to link 2. The tool (spoon) direction is theta1+theta2+theta3.
// Power-on (every servo at 7500): theta = (pi/2, 0, 0), all links straight along +y.
#pragma once

#include <array>
#include <cstdint>

#include "mealassist/arm/frames.hpp"

namespace mealassist::arm {

inline constexpr int kJointCount = 3;
inline constexpr double kPi = 3.14159265358979323846;

/// Link lengths, mm (thesis: l1 = 69, l2 = 66, l3 = 85).
struct LinkLengthsMm {
  double l1_mm = 69.0;
  double l2_mm = 66.0;
  double l3_mm = 85.0;
};

/// Joint angles, rad; index 0 is joint 1 (the base). See the file comment for the signs.
struct JointAngles {
  std::array<double, kJointCount> theta_rad{};
  double& operator[](int i) { return theta_rad[static_cast<std::size_t>(i)]; }
  double operator[](int i) const { return theta_rad[static_cast<std::size_t>(i)]; }
};

/// Joint positions from FK, arm frame (mm): elbow = (x1, y1), wrist = (x2, y2), tip = (x3, y3).
struct ArmPose {
  PlanarPointMm elbow;
  PlanarPointMm wrist;
  PlanarPointMm tip;
  double tool_angle_rad = 0.0;  // theta1 + theta2 + theta3 (pi/2 = spoon along +y)
};

/// Which of the two IK branches. positive_theta2 is the thesis's (theta2 = acos(..) >= 0).
enum class Elbow : std::uint8_t { positive_theta2, negative_theta2 };

/// Why a target is refused. none = accepted.
enum class Refusal : std::uint8_t {
  none,
  non_finite,           // a NaN or infinite coordinate or angle
  out_of_plane,         // |z| (height off the arm's plane) above the configured tolerance
  too_far,              // wrist beyond l1 + l2 from the base
  too_near,             // wrist closer than |l1 - l2| to the base
  joint_limit,          // a joint angle outside its configured limits (see .joint)
  outside_safe_counts,  // a servo count outside the configured safe range (see .joint)
  singular,             // a straight-line path through a stretched / folded pose (theta2 ~ 0, pi)
  state_over_limit,     // a move's start velocity / acceleration is beyond the motion limits
};

/// Stable lower-case name of a refusal ("out_of_plane", ...), for logs and the CLI.
const char* to_string(Refusal r);

/// FK (4.2-4.4).
ArmPose forward_kinematics(const LinkLengthsMm& links, const JointAngles& q);

/// IK result: status none means angles is valid.
struct IkResult {
  Refusal status = Refusal::none;
  JointAngles angles;
};

/// IK with the third link parallel to the arm's +y axis (4.5-4.11), atan2 form:
///   wrist = (x, y - l3); c2 = (r^2 - l1^2 - l2^2) / (2 l1 l2); theta2 = +-atan2(sqrt(1-c2^2), c2);
///   theta1 = atan2(wy, wx) - atan2(l2 sin theta2, l1 + l2 cos theta2); theta3 = pi/2 - theta1 -
///   theta2.
/// Only too_far / too_near / non_finite are reported here (1e-9 mm of rounding slack at the
/// reach boundaries). Angles are returned in windows centred on the power-on pose:
/// theta1 in [-pi/2, 3pi/2) (i.e. within pi of +y), theta2 in [-pi, pi], theta3 in (-pi, pi].
IkResult inverse_kinematics(const LinkLengthsMm& links, const PlanarPointMm& tip, Elbow elbow);

}  // namespace mealassist::arm
