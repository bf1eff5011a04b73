// Plain value types of the stereo module: pixels and the per-measurement result with its
// status. Its 3D points are mealassist::CameraPointMm (common/camera_point.hpp), in the rig
// frame below, the one camera frame of the whole program (the arm takes its targets in it).
//
// THE RIG FRAME (every 3D point of mealassist::stereo is in it, in millimetres):
//   origin  midway between the two cameras' optical centres;
//   +X      along the baseline, from the right camera toward the left camera
//           ("left"/"right" as seen from behind the cameras, looking where they look);
//   +Y      up (perpendicular to X, the mean "up" of the two cameras);
//   +Z      forward, the viewing direction (toward the person);  X x Y = Z (right-handed).
// The right camera sits at X = -L/2 (the thesis's camera 1), the left one at X = +L/2
// (camera 2). In this frame the thesis's equations 2.1-2.7 hold as written (SPEC section 3).
#pragma once

#include "mealassist/common/camera_point.hpp"

namespace mealassist::stereo {

/// A pixel position, OpenCV convention: (0, 0) is the centre of the top-left pixel,
/// x to the right, y down.
struct PixelPoint {
  double x_px = 0.0;
  double y_px = 0.0;
};

/// Why a triangulation did or did not give a point.
enum class TriangulationStatus {
  kOk,                    ///< point_rig_mm is finite and in front of both cameras
  kInvalidInput,          ///< a pixel coordinate is NaN or infinite
  kOutsideImage,          ///< a pixel lies outside the image (or the lens model cannot invert it)
  kNonPositiveDisparity,  ///< the two rays are parallel or meet behind the cameras
  kBehindCamera,          ///< a ray points backwards, or the point lies behind a camera
};

const char* to_string(TriangulationStatus status);

/// One triangulated point. When status != kOk, point_rig_mm is (0, 0, 0) and the residuals
/// are 0: never infinite or NaN.
struct StereoMeasurement {
  TriangulationStatus status = TriangulationStatus::kInvalidInput;
  CameraPointMm point_rig_mm;
  /// Largest distance between an observed pixel and the point reprojected into that image.
  double reprojection_px = 0.0;
  /// Angle of one camera's ray off the epipolar plane of the other's (the plane through the
  /// baseline and that ray), in pixels of the first camera (pinhole: the right ray against
  /// the left ray's plane; angle model: the left ray against camera 1's, the right one's):
  /// about the vertical mismatch of a rectified pair. A wrong left-right match shows up
  /// here: reject matches above a few pixels.
  double epipolar_px = 0.0;

  bool ok() const { return status == TriangulationStatus::kOk; }
};

/// Where a 3D point appears in both images. visible is false when the point is behind
/// either camera (the pixels are then meaningless); pixels may lie outside the image.
struct StereoProjection {
  bool visible = false;
  PixelPoint left;
  PixelPoint right;
};

}  // namespace mealassist::stereo
