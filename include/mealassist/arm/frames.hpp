// Frames of the arm module and the camera-to-arm transform (thesis 4.1, SPEC 5).
//
// Camera frame (mm) = the stereo module's rig frame (include/mealassist/stereo/types.hpp), its
// points mealassist::CameraPointMm (common/camera_point.hpp, the type stereo triangulates into):
// origin midway between the two cameras; +X along the baseline from the right camera toward
// the left one (i.e. to the LEFT as seen from behind the cameras), +Y up, +Z forward toward
// the person; right-handed. If the rig frame changes, only CameraToArm changes: it is config.
//
// Arm frame (mm): origin at joint 1 (the base servo axis); x and y span the arm's plane (thesis
// Fig. 4.5: y along the straight power-on pose, toward the person); z = x cross y, out of the
// plane. The thesis (4.1) mounts the arm so that its plane is the cameras' X-Z plane:
//   x = -X,  y = Z - 350,  z = Y
// so, seen from behind the cameras: x to the right, y toward the person, z up (right-handed;
// z is the height of the target off the arm's plane). The same rotation would also be right
// for a camera frame with X to the right and Y down (then z points down).
// The planar arm can only reach z = 0; z is reported so callers can refuse targets out of the
// plane (and a future 4th axis can consume it). See docs/arm.md.
#pragma once

#include <array>

#include "mealassist/common/camera_point.hpp"

namespace mealassist::arm {

/// A point in the arm frame, mm: x_mm, y_mm in the arm's plane, z_mm out of it.
struct ArmPointMm {
  double x_mm = 0.0;
  double y_mm = 0.0;
  double z_mm = 0.0;
};

/// A point in the arm's plane, mm (arm frame, z = 0).
struct PlanarPointMm {
  double x_mm = 0.0;
  double y_mm = 0.0;
};

/// Rigid transform from the camera frame to the arm frame: p_arm = R * p_cam + t.
/// R is row-major and must be a proper rotation (orthonormal, det +1); validate() checks it.
struct CameraToArm {
  std::array<double, 9> rotation{-1.0, 0.0, 0.0,           // arm x = -X
                                 0.0,  0.0, 1.0,           // arm y =  Z
                                 0.0,  1.0, 0.0};          // arm z =  Y
  std::array<double, 3> translation_mm{0.0, -350.0, 0.0};  // arm y = Z - 350

  /// The thesis's mounting (4.1) with its 350 mm camera-to-base distance along Z.
  static CameraToArm thesis(double camera_to_base_mm = 350.0);

  ArmPointMm apply(const CameraPointMm& p) const;
  /// The inverse transform (arm frame -> camera frame).
  CameraPointMm inverse(const ArmPointMm& p) const;
};

/// Throws mealassist::ConfigError naming the problem when the transform has a non-finite
/// entry or its rotation is not orthonormal with determinant +1 (tolerance 1e-6).
void validate(const CameraToArm& transform);

}  // namespace mealassist::arm
