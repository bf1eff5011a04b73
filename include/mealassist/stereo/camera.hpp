// One camera's intrinsics and its lens distortion (OpenCV's pinhole model with the
// 5-coefficient radial-tangential distortion k1, k2, p1, p2, k3).
#pragma once

#include "mealassist/stereo/types.hpp"

namespace mealassist::stereo {

/// OpenCV distortion coefficients (k1, k2, p1, p2, k3). Barrel distortion has k1 < 0.
struct LensDistortion {
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0, k3 = 0.0;
};

/// Pinhole intrinsics in pixels plus the lens distortion and the image size.
struct CameraIntrinsics {
  int width_px = 0;
  int height_px = 0;
  double fx_px = 0.0;  ///< focal length in pixels, x
  double fy_px = 0.0;  ///< focal length in pixels, y
  double cx_px = 0.0;  ///< principal point x
  double cy_px = 0.0;  ///< principal point y
  LensDistortion distortion;
};

/// Normalized image coordinates (x/z, y/z of a camera-frame ray; x right, y down).
struct NormalizedPoint {
  double x = 0.0;
  double y = 0.0;
};

/// Applies the lens distortion to an ideal normalized point.
NormalizedPoint distort(const LensDistortion& d, NormalizedPoint ideal);

/// The radial lens model r_d = r (1 + k1 r^2 + k2 r^4 + k3 r^6) folds over where it stops
/// growing with r (large negative coefficients, e.g. a few-frame calibration's k3): the ideal
/// radius of the first fold, and the distorted radius it maps to (normalized units; infinity
/// when the model does not fold up to r = 3, i.e. far outside any real field of view).
struct LensFold {
  double ideal_radius = 0.0;
  double distorted_radius = 0.0;
};
LensFold lens_fold(const LensDistortion& d);

/// Inverts distort() by fixed-point iteration (as cv::undistortPoints, but iterated to
/// convergence). Returns false when it does not converge (far outside the lens's range) or
/// the point lies beyond the lens model's fold (outside its valid region, where one observed
/// point has two ideal ones).
bool undistort(const LensDistortion& d, NormalizedPoint distorted, NormalizedPoint& ideal);

/// Ideal normalized point -> observed (distorted) pixel.
PixelPoint normalized_to_pixel(const CameraIntrinsics& cam, NormalizedPoint ideal);

/// Observed pixel -> ideal normalized point (lens distortion removed). False when the
/// distortion cannot be inverted there.
bool pixel_to_normalized(const CameraIntrinsics& cam, PixelPoint pixel, NormalizedPoint& ideal);

/// Observed pixel -> the pixel an ideal (distortion-free) camera with the same K would see.
bool undistort_pixel(const CameraIntrinsics& cam, PixelPoint pixel, PixelPoint& undistorted);

/// True when the pixel lies on the image (within half a pixel of its border pixels).
bool inside_image(const CameraIntrinsics& cam, PixelPoint pixel);

}  // namespace mealassist::stereo
