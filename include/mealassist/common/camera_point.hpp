// The one 3D point type of the camera (rig) frame, shared by the stereo module (which
// triangulates and projects in it) and the arm module (which takes its targets in it), so
// perception hands its points to control without a conversion.
#pragma once

namespace mealassist {

/// A point in the camera (rig) frame, millimetres: origin midway between the two cameras'
/// optical centres, +X along the baseline toward the left camera, +Y up, +Z forward toward
/// the person (the frame's full definition: include/mealassist/stereo/types.hpp).
struct CameraPointMm {
  double x_mm = 0.0;
  double y_mm = 0.0;
  double z_mm = 0.0;
};

}  // namespace mealassist
