// Joint angle <-> KONDO ICS position count (thesis 4.12, 4.13 as corrected in SPEC 5).
//
//   kappa = (11500 - 3500) / (3 pi / 2) = 1697.65 counts per rad
//   s1 = 7500 + kappa (pi/2 - theta1),  s2 = 7500 - kappa theta2,  s3 = 7500 + kappa theta3
//
// Every joint uses the one form  s = centre_counts + sign * counts_per_rad * (theta -
// theta_at_centre), so a servo mounted the other way round (sign) or trimmed (centre_counts) is a
// config change.
#pragma once

#include <array>

#include "mealassist/arm/kinematics.hpp"

namespace mealassist::arm {

inline constexpr int kIcsMinCounts = 3500;  // ICS position range (KONDO.md)
inline constexpr int kIcsMaxCounts = 11500;
inline constexpr int kIcsCentreCounts = 7500;  // neutral: the power-on position
inline constexpr double kKappaCountsPerRad =
    (kIcsMaxCounts - kIcsMinCounts) / (1.5 * kPi);  // 1697.652726...

/// How one joint's angle maps to its servo's position count.
struct ServoJointMap {
  int sign = 1;                             // +1 or -1: count grows with (+1) or against (-1) theta
  double theta_at_centre_rad = 0.0;         // joint angle when the servo reads centre_counts
  double centre_counts = kIcsCentreCounts;  // 7500 + per-servo trim (horn offset), counts
  double counts_per_rad = kKappaCountsPerRad;
};

/// The thesis's maps (4.13 corrected): joint 1 (-1, pi/2), joint 2 (-1, 0), joint 3 (+1, 0).
std::array<ServoJointMap, kJointCount> thesis_servo_maps();

/// Servo positions, ICS counts; index 0 is joint 1.
struct ServoCounts {
  std::array<int, kJointCount> counts{};
  int operator[](int i) const { return counts[static_cast<std::size_t>(i)]; }
  bool operator==(const ServoCounts&) const = default;
};

/// Unrounded count for an angle (pure conversion, no range check).
double counts_exact(const ServoJointMap& map, double theta_rad);
/// Count rounded to the nearest integer (pure conversion, no range check: use Arm::check
/// to get counts that are validated).
int counts_rounded(const ServoJointMap& map, double theta_rad);
/// Inverse: the joint angle a count stands for.
double angle_from_counts(const ServoJointMap& map, double counts);

}  // namespace mealassist::arm
