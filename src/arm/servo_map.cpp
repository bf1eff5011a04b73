#include "mealassist/arm/servo_map.hpp"

#include <climits>
#include <cmath>

namespace mealassist::arm {

std::array<ServoJointMap, kJointCount> thesis_servo_maps() {
  return {ServoJointMap{-1, 0.5 * kPi, kIcsCentreCounts, kKappaCountsPerRad},
          ServoJointMap{-1, 0.0, kIcsCentreCounts, kKappaCountsPerRad},
          ServoJointMap{+1, 0.0, kIcsCentreCounts, kKappaCountsPerRad}};
}

double counts_exact(const ServoJointMap& map, double theta_rad) {
  return map.centre_counts +
         static_cast<double>(map.sign) * map.counts_per_rad * (theta_rad - map.theta_at_centre_rad);
}

int counts_rounded(const ServoJointMap& map, double theta_rad) {
  const double c = counts_exact(map, theta_rad);
  // Saturate instead of undefined behaviour; such values fail every range check downstream.
  if (!(c > static_cast<double>(INT_MIN) + 1.0)) return INT_MIN;
  if (!(c < static_cast<double>(INT_MAX) - 1.0)) return INT_MAX;
  return static_cast<int>(std::lround(c));
}

double angle_from_counts(const ServoJointMap& map, double counts) {
  return map.theta_at_centre_rad +
         (counts - map.centre_counts) / (static_cast<double>(map.sign) * map.counts_per_rad);
}

}  // namespace mealassist::arm
