// Camera pairs used by the stereo tests.
#pragma once

#include "mealassist/stereo/calibration.hpp"

namespace mealassist::stereo::testing {

/// A deliberately imperfect rig: yaw, pitch and roll on both cameras, off-centre principal
/// points, different lenses (pinhole + distortion; calib.angle holds the fit).
inline StereoCalibration tilted_rig() {
  AngleModelParams p;
  p.baseline_mm = 120.0;
  p.width_px = 640;
  p.height_px = 480;
  p.camera1 = {58.0, 45.0, 92.0, 88.5, 1.2, 331.0, 236.0};
  p.camera2 = {57.0, 44.0, 88.7, 91.0, -0.7, 312.5, 247.0};
  StereoCalibration c = calibration_from_angle_model(p, {-0.28, 0.09, 0.001, -0.0008, -0.01},
                                                     {-0.22, 0.05, -0.0006, 0.0005, 0.0});
  return c;
}

}  // namespace mealassist::stereo::testing
