// Stereo calibration files: YAML written and read with cv::FileStorage (OpenCV style:
// K_left, D_left, K_right, D_right, R, T, image size, RMS errors, and the fitted angle model).
#pragma once

#include <string>

#include "mealassist/stereo/calibration.hpp"

namespace mealassist::io {

/// Writes the calibration. Throws ConfigError naming the file and the field when
/// stereo::check_calibration refuses it (nothing is written then), IoError naming the file
/// when it cannot be written.
void write_calibration(const std::string& path, const stereo::StereoCalibration& calib);

/// Reads and validates a calibration. Throws ConfigError naming the file and the field when
/// the file is missing, not YAML, lacks a field, or holds an impossible value (non-positive
/// focal length, non-rotation R, zero baseline, ...), including everything
/// stereo::check_calibration refuses (baseline under 10 mm, a camera facing away, distortion
/// coefficients out of bounds or not invertible over the image).
stereo::StereoCalibration read_calibration(const std::string& path);

}  // namespace mealassist::io
