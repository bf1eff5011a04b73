#include "mealassist/arm/arm.hpp"

#include <cmath>
#include <string>

#include "mealassist/common/error.hpp"

namespace mealassist::arm {
namespace {

[[noreturn]] void fail(const std::string& what) { throw ConfigError("arm: " + what); }

std::string joint_name(int i) { return "joint " + std::to_string(i + 1); }

bool inside(double v, const JointLimit& lim) { return v >= lim.min_rad && v <= lim.max_rad; }

// A revolute joint's angle and angle +- 2 pi are the same pose of that link; pick the one
// inside the joint's window when there is one (the window is at most 2 pi wide).
double fit_window(double v, const JointLimit& lim) {
  if (inside(v, lim)) return v;
  if (inside(v + 2.0 * kPi, lim)) return v + 2.0 * kPi;
  if (inside(v - 2.0 * kPi, lim)) return v - 2.0 * kPi;
  return v;
}

}  // namespace

void validate(const ArmConfig& c) {
  const double lengths[] = {c.links.l1_mm, c.links.l2_mm, c.links.l3_mm};
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(lengths[i]) || lengths[i] <= 0.0) {
      fail("link l" + std::to_string(i + 1) + "_mm = " + std::to_string(lengths[i]) +
           " must be a positive length");
    }
  }
  validate(c.camera_to_arm);
  if (!std::isfinite(c.plane_tolerance_mm) || c.plane_tolerance_mm < 0.0) {
    fail("plane_tolerance_mm = " + std::to_string(c.plane_tolerance_mm) + " must be >= 0");
  }
  if (c.elbow != Elbow::positive_theta2 && c.elbow != Elbow::negative_theta2) {
    fail("elbow must be positive_theta2 or negative_theta2");
  }
  for (int i = 0; i < kJointCount; ++i) {
    const JointLimit& lim = c.joint_limits[static_cast<std::size_t>(i)];
    if (!std::isfinite(lim.min_rad) || !std::isfinite(lim.max_rad) || lim.min_rad > lim.max_rad) {
      fail(joint_name(i) + " limits [" + std::to_string(lim.min_rad) + ", " +
           std::to_string(lim.max_rad) + "] rad must be finite with min <= max");
    }
    if (lim.max_rad - lim.min_rad > 2.0 * kPi) {
      fail(joint_name(i) + " limits span more than 2 pi rad");
    }
    const ServoJointMap& m = c.servos[static_cast<std::size_t>(i)];
    if (m.sign != 1 && m.sign != -1) {
      fail(joint_name(i) + " servo sign = " + std::to_string(m.sign) + " must be +1 or -1");
    }
    if (!std::isfinite(m.counts_per_rad) || m.counts_per_rad <= 0.0) {
      fail(joint_name(i) + " counts_per_rad = " + std::to_string(m.counts_per_rad) +
           " must be positive");
    }
    if (!std::isfinite(m.theta_at_centre_rad))
      fail(joint_name(i) + " theta_at_centre_rad is not finite");
    if (!std::isfinite(m.centre_counts) || m.centre_counts < kIcsMinCounts ||
        m.centre_counts > kIcsMaxCounts) {
      fail(joint_name(i) + " centre_counts = " + std::to_string(m.centre_counts) +
           " must lie in the ICS range 3500..11500");
    }
  }
  if (c.safe_counts.min_counts < kIcsMinCounts || c.safe_counts.max_counts > kIcsMaxCounts ||
      c.safe_counts.min_counts >= c.safe_counts.max_counts) {
    fail("safe count range " + std::to_string(c.safe_counts.min_counts) + ".." +
         std::to_string(c.safe_counts.max_counts) +
         " must be non-empty and inside the ICS range 3500..11500");
  }
}

Arm::Arm(const ArmConfig& config) : config_(config) { validate(config_); }

JointTarget Arm::solve(const CameraPointMm& target) const {
  if (!std::isfinite(target.x_mm) || !std::isfinite(target.y_mm) || !std::isfinite(target.z_mm)) {
    JointTarget out;
    out.reason = Refusal::non_finite;
    return out;
  }
  return solve(config_.camera_to_arm.apply(target));
}

JointTarget Arm::solve(const ArmPointMm& target) const {
  JointTarget out;
  if (!std::isfinite(target.x_mm) || !std::isfinite(target.y_mm) || !std::isfinite(target.z_mm)) {
    out.reason = Refusal::non_finite;
    return out;
  }
  if (std::fabs(target.z_mm) > config_.plane_tolerance_mm) {
    out.reason = Refusal::out_of_plane;
    out.out_of_plane_mm = target.z_mm;
    return out;
  }
  out = solve_planar(PlanarPointMm{target.x_mm, target.y_mm});
  out.out_of_plane_mm = target.z_mm;
  return out;
}

JointTarget Arm::solve_planar(const PlanarPointMm& tip) const {
  const IkResult ik = inverse_kinematics(config_.links, tip, config_.elbow);
  if (ik.status != Refusal::none) {
    JointTarget out;
    out.reason = ik.status;
    return out;
  }
  JointAngles q = ik.angles;
  q[0] = fit_window(q[0], config_.joint_limits[0]);
  q[2] = fit_window(q[2], config_.joint_limits[2]);
  return check(q);
}

JointTarget Arm::check(const JointAngles& q) const {
  JointTarget out;
  out.angles = q;
  for (int i = 0; i < kJointCount; ++i) {
    if (!std::isfinite(q[i])) {
      out.reason = Refusal::non_finite;
      out.joint = i + 1;
      return out;
    }
  }
  for (int i = 0; i < kJointCount; ++i) {
    if (!inside(q[i], config_.joint_limits[static_cast<std::size_t>(i)])) {
      out.reason = Refusal::joint_limit;
      out.joint = i + 1;
      return out;
    }
  }
  for (int i = 0; i < kJointCount; ++i) {
    const int s = counts_rounded(config_.servos[static_cast<std::size_t>(i)], q[i]);
    if (s < config_.safe_counts.min_counts || s > config_.safe_counts.max_counts) {
      out.reason = Refusal::outside_safe_counts;
      out.joint = i + 1;
      return out;
    }
    out.counts.counts[static_cast<std::size_t>(i)] = s;
  }
  return out;
}

ArmPose Arm::forward(const JointAngles& q) const { return forward_kinematics(config_.links, q); }

JointAngles Arm::angles_from_counts(const ServoCounts& counts) const {
  JointAngles q;
  for (int i = 0; i < kJointCount; ++i) {
    q[i] = angle_from_counts(config_.servos[static_cast<std::size_t>(i)], counts[i]);
  }
  return q;
}

JointAngles Arm::power_on_pose() const {
  return angles_from_counts(ServoCounts{{kIcsCentreCounts, kIcsCentreCounts, kIcsCentreCounts}});
}

}  // namespace mealassist::arm
