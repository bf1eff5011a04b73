#include "mealassist/arm/frames.hpp"

#include <cmath>
#include <string>

#include "mealassist/common/error.hpp"

namespace mealassist::arm {

CameraToArm CameraToArm::thesis(double camera_to_base_mm) {
  CameraToArm t;
  t.translation_mm = {0.0, -camera_to_base_mm, 0.0};
  return t;
}

ArmPointMm CameraToArm::apply(const CameraPointMm& p) const {
  const auto& r = rotation;
  return ArmPointMm{r[0] * p.x_mm + r[1] * p.y_mm + r[2] * p.z_mm + translation_mm[0],
                    r[3] * p.x_mm + r[4] * p.y_mm + r[5] * p.z_mm + translation_mm[1],
                    r[6] * p.x_mm + r[7] * p.y_mm + r[8] * p.z_mm + translation_mm[2]};
}

CameraPointMm CameraToArm::inverse(const ArmPointMm& p) const {
  // p_cam = R^T (p_arm - t)
  const auto& r = rotation;
  const double dx = p.x_mm - translation_mm[0];
  const double dy = p.y_mm - translation_mm[1];
  const double dz = p.z_mm - translation_mm[2];
  return CameraPointMm{r[0] * dx + r[3] * dy + r[6] * dz, r[1] * dx + r[4] * dy + r[7] * dz,
                       r[2] * dx + r[5] * dy + r[8] * dz};
}

void validate(const CameraToArm& transform) {
  for (double v : transform.rotation) {
    if (!std::isfinite(v)) throw ConfigError("arm: camera_to_arm.rotation has a non-finite entry");
  }
  for (double v : transform.translation_mm) {
    if (!std::isfinite(v)) {
      throw ConfigError("arm: camera_to_arm.translation_mm has a non-finite entry");
    }
  }
  const auto& r = transform.rotation;
  constexpr double kTol = 1e-6;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      double dot = 0.0;
      for (int k = 0; k < 3; ++k) dot += r[3 * i + k] * r[3 * j + k];
      const double want = (i == j) ? 1.0 : 0.0;
      if (std::fabs(dot - want) > kTol) {
        throw ConfigError("arm: camera_to_arm.rotation is not orthonormal (rows " +
                          std::to_string(i) + " and " + std::to_string(j) + " give " +
                          std::to_string(dot) + ")");
      }
    }
  }
  const double det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) +
                     r[2] * (r[3] * r[7] - r[4] * r[6]);
  if (std::fabs(det - 1.0) > kTol) {
    throw ConfigError("arm: camera_to_arm.rotation has determinant " + std::to_string(det) +
                      " (a mirror, not a rotation); it must be +1");
  }
}

}  // namespace mealassist::arm
