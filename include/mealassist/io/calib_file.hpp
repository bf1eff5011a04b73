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

/// A calibration made elsewhere with OpenCV's stereoCalibrate, as OpenCV's own stereo_calib
/// sample writes it: `intrinsics.yml` with M1, D1, M2, D2 (K1 / K2 and cameraMatrix1 / 2 are
/// accepted too) and `extrinsics.yml` with R and T (or both in one file: give the same path
/// twice). Camera 1 is the left one (p_right = R p_left + T). The files hold no image size and
/// T is in the unit of the board's square size given to the calibration: both are stated by
/// the caller (t_unit_mm = millimetres per unit of T, e.g. 25 for 25 mm squares calibrated with
/// square size 1). Distortion with 4 or 5 coefficients, or the rational model's 8 / 12 / 14
/// when the coefficients past k3 are 0 (others cannot be represented: refused). The angle
/// model is fitted on load. Throws ConfigError naming the file and field.
stereo::StereoCalibration read_opencv_stereo_calibration(const std::string& intrinsics_path,
                                                         const std::string& extrinsics_path,
                                                         int width_px, int height_px,
                                                         double t_unit_mm);
/// True when the file looks like OpenCV's intrinsics.yml (has M1 or K1 or cameraMatrix1).
bool is_opencv_stereo_intrinsics(const std::string& path);

}  // namespace mealassist::io
