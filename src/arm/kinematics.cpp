#include "mealassist/arm/kinematics.hpp"

#include <algorithm>
#include <cmath>

namespace mealassist::arm {

const char* to_string(Refusal r) {
  switch (r) {
    case Refusal::none:
      return "none";
    case Refusal::non_finite:
      return "non_finite";
    case Refusal::out_of_plane:
      return "out_of_plane";
    case Refusal::too_far:
      return "too_far";
    case Refusal::too_near:
      return "too_near";
    case Refusal::joint_limit:
      return "joint_limit";
    case Refusal::outside_safe_counts:
      return "outside_safe_counts";
    case Refusal::singular:
      return "singular";
    case Refusal::state_over_limit:
      return "state_over_limit";
  }
  return "unknown";
}

ArmPose forward_kinematics(const LinkLengthsMm& links, const JointAngles& q) {
  const double a1 = q[0];
  const double a12 = a1 + q[1];
  const double a123 = a12 + q[2];
  ArmPose pose;
  pose.elbow = {links.l1_mm * std::cos(a1), links.l1_mm * std::sin(a1)};
  pose.wrist = {pose.elbow.x_mm + links.l2_mm * std::cos(a12),
                pose.elbow.y_mm + links.l2_mm * std::sin(a12)};
  pose.tip = {pose.wrist.x_mm + links.l3_mm * std::cos(a123),
              pose.wrist.y_mm + links.l3_mm * std::sin(a123)};
  pose.tool_angle_rad = a123;
  return pose;
}

IkResult inverse_kinematics(const LinkLengthsMm& links, const PlanarPointMm& tip, Elbow elbow) {
  IkResult out;
  if (!std::isfinite(tip.x_mm) || !std::isfinite(tip.y_mm)) {
    out.status = Refusal::non_finite;
    return out;
  }
  const double l1 = links.l1_mm;
  const double l2 = links.l2_mm;
  // (4.6): the spoon is parallel to +y, so the wrist sits l3 behind the tip.
  const double wx = tip.x_mm;
  const double wy = tip.y_mm - links.l3_mm;
  const double r2 = wx * wx + wy * wy;
  const double r = std::sqrt(r2);
  const double r_max = l1 + l2;
  const double r_min = std::fabs(l1 - l2);
  constexpr double kSlackMm = 1e-9;  // rounding only; anything beyond is refused
  if (r > r_max + kSlackMm) {
    out.status = Refusal::too_far;
    return out;
  }
  if (r < r_min - kSlackMm || r < kSlackMm) {  // r ~ 0: base direction undefined
    out.status = Refusal::too_near;
    return out;
  }
  // (4.7) in atan2 form. 1 - c2^2 is factored as (r_max^2 - r^2)(r^2 - r_min^2) / (2 l1 l2)^2
  // so it keeps full precision near the straight and the folded poses.
  const double two_l1l2 = 2.0 * l1 * l2;
  const double c2 = std::clamp((r2 - l1 * l1 - l2 * l2) / two_l1l2, -1.0, 1.0);
  const double far = std::max(0.0, r_max * r_max - r2);
  const double near = std::max(0.0, r2 - r_min * r_min);
  double s2 = std::sqrt(far * near) / two_l1l2;
  if (elbow == Elbow::negative_theta2) s2 = -s2;
  const double theta2 = std::atan2(s2, c2);
  // (4.8)-(4.10) in atan2 form: no quadrant case split (the thesis's asin form loses the
  // quadrant when the wrist is left of the base, x2 < 0).
  double theta1 = std::atan2(wy, wx) - std::atan2(l2 * s2, l1 + l2 * c2);
  if (theta1 < -0.5 * kPi) theta1 += 2.0 * kPi;
  if (theta1 >= 1.5 * kPi) theta1 -= 2.0 * kPi;
  // (4.11), wrapped to (-pi, pi].
  double theta3 = 0.5 * kPi - theta1 - theta2;
  if (theta3 <= -kPi) theta3 += 2.0 * kPi;
  if (theta3 > kPi) theta3 -= 2.0 * kPi;
  out.angles.theta_rad = {theta1, theta2, theta3};
  return out;
}

}  // namespace mealassist::arm
