// A stereo calibration (OpenCV's model), the thesis's angle-model parameters, and how one
// is fitted from the other. Pure: values in, values out (the OpenCV calls are maths only).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "mealassist/stereo/camera.hpp"
#include "mealassist/stereo/types.hpp"

namespace mealassist::stereo {

/// One camera of the angle model (thesis 2.1, 2.2), degrees. Beyond the thesis: the centre
/// (the pixel on the optical axis; the thesis assumes the image centre) and the roll.
struct AngleCameraParams {
  double alpha_deg = 0.0;    ///< horizontal view angle over the full image width
  double beta_deg = 0.0;     ///< vertical view angle over the full image height
  double theta0_deg = 90.0;  ///< optical axis angle in the X-Z plane, measured from -X (90 =
                             ///< straight ahead, >90 turned toward +X)
  double phi0_deg = 90.0;    ///< optical axis angle from +Y (90 = level, <90 looks up)
  double roll_deg = 0.0;     ///< rotation about the optical axis (from rig X toward Y); thesis: 0
  double centre_x_px = 0.0;  ///< thesis: xmax / 2
  double centre_y_px = 0.0;  ///< thesis: ymax / 2
};

/// The angle model's parameters: camera 1 is the RIGHT camera at X = -L/2, camera 2 the
/// LEFT camera at X = +L/2 (rig frame, see types.hpp).
struct AngleModelParams {
  double baseline_mm = 0.0;   ///< L
  int width_px = 0;           ///< xmax
  int height_px = 0;          ///< ymax
  AngleCameraParams camera1;  ///< right camera
  AngleCameraParams camera2;  ///< left camera
};

/// A full stereo calibration, OpenCV convention: a point p_left in the left camera's frame
/// (x right, y down, z forward, mm) is p_right = R * p_left + T in the right camera's frame.
struct StereoCalibration {
  CameraIntrinsics left;
  CameraIntrinsics right;
  std::array<double, 9> R{1, 0, 0, 0, 1, 0, 0, 0, 1};  ///< row-major rotation, left -> right
  std::array<double, 3> T_mm{0, 0, 0};                 ///< translation, left -> right, mm
  AngleModelParams angle;                              ///< fitted by fit_angle_model()
  double rms_reprojection_px = 0;  ///< from the calibration (0 when not calibrated)
  double rms_epipolar_px =
      0;  ///< RMS distance of the right ray from the left ray's epipolar plane (px)
  /// OpenCV's stereo_calib sample's "average epipolar err": mean over corners of the left
  /// plus the right point-to-epipolar-line distance (undistorted px). 0 when not calibrated.
  double opencv_sample_epipolar_px = 0;
  int pairs_used = 0;  ///< image pairs the calibration used
};

/// The rig frame (types.hpp) expressed in the left camera's frame: p_rig = R * (p_left - origin).
struct RigFrame {
  std::array<double, 9> R_rig_from_left{};
  std::array<double, 3> origin_left_mm{};
};

/// Builds the rig frame of a calibration: origin = midpoint of the optical centres,
/// X = unit vector from the right centre to the left centre, Y = the mean of the two
/// cameras' up directions (-y) made orthogonal to X, Z = X x Y.
RigFrame rig_frame(const StereoCalibration& calib);

/// Fits the angle-model parameters to a calibration (closed form, exact up to rounding):
///   L = |T|; alpha = 2 atan(W / (2 fx)), beta = 2 atan(H / (2 fy)); centre = (cx, cy);
///   theta0, phi0, roll = the yaw-pitch-roll (Y-X-Z) angles of each camera's rotation in
///   the rig frame: R_cam_to_rig = Ry(theta0 - 90) * Rx(90 - phi0) * Rz(roll) * S, with
///   S = diag(-1, -1, 1) (camera x right, y down -> rig X left, Y up).
/// With the lens distortion removed first, the angle model then gives the same rays as
/// the pinhole model for every pixel.
AngleModelParams fit_angle_model(const StereoCalibration& calib);

/// The inverse: a calibration whose cameras are described by angle-model parameters and
/// lens distortions (e.g. the thesis hardware). fx = W / (2 tan(alpha/2)) etc.
StereoCalibration calibration_from_angle_model(const AngleModelParams& params,
                                               const LensDistortion& left_lens,
                                               const LensDistortion& right_lens);

/// The thesis hardware (SPEC section 2): 640x480, alpha 51.48, beta 39.30, L 232.28 mm,
/// theta01 90.49 (right camera), theta02 90.57 (left camera), phi0 90, centred optical axis,
/// and a webcam-like barrel distortion (k1 about -0.15), slightly different per lens.
/// alpha and beta are the view angles of the distorted image (edge to edge), so the focal
/// lengths are a little longer than W / (2 tan(alpha/2)); calib.angle holds the fit.
StereoCalibration thesis_hardware();

/// The angle-model parameters for the thesis's linear 2.1 / 2.2 on raw (uncorrected) pixels:
/// as calib.angle, but alpha and beta are the real view angles of the distorted image (the
/// angle between the rays through the left and right, top and bottom image edges).
AngleModelParams thesis_linear_params(const StereoCalibration& calib);

/// Why a calibration cannot describe a working rig. field is empty when it can; otherwise
/// it names the calibration-file field at fault (e.g. "T", "D_left",
/// "angle_model.camera1_right.theta0_deg") and what says what is wrong, with a hint.
struct CalibrationProblem {
  std::string field;
  std::string what;
  bool ok() const { return field.empty(); }
};

/// Limits of check_calibration (documented in docs/stereo.md).
inline constexpr double kMinBaselineMm = 10.0;         ///< shorter: the same images on both sides?
inline constexpr double kMaxAxisOffForwardDeg = 45.0;  ///< |theta0 - 90|, |phi0 - 90| at most
inline constexpr double kMaxRadialCoeff = 1000.0;      ///< |k1|, |k2|, |k3| at most
inline constexpr double kMaxTangentialCoeff = 1.0;     ///< |p1|, |p2| at most

/// Checks a calibration before it is written or used: finite, bounded distortion
/// coefficients whose lens model inverts at the image's corners and edge midpoints; a
/// baseline of at least kMinBaselineMm; both cameras' optical axes (theta0, phi0 of
/// calib.angle) within kMaxAxisOffForwardDeg of straight ahead (90 deg). The first problem
/// found is returned.
CalibrationProblem check_calibration(const StereoCalibration& calib);

/// Chessboard corners seen by both cameras, one entry per image pair. Corners are in
/// OpenCV's order (row by row, board_cols per row); the board lies in its own z = 0 plane.
struct ChessboardObservations {
  int board_cols = 9;       ///< inner corners per row
  int board_rows = 6;       ///< inner corners per column
  double square_mm = 25.0;  ///< side of one square
  int width_px = 0;         ///< image size (both cameras)
  int height_px = 0;
  std::vector<std::vector<PixelPoint>> left;
  std::vector<std::vector<PixelPoint>> right;
};

/// Board corner positions in the board's frame (mm, z = 0), OpenCV's order.
std::vector<std::array<double, 3>> board_points(int cols, int rows, double square_mm);

/// Calibrates the pair: cv::calibrateCamera per camera (k1, k2, p1, p2, k3) for a start,
/// then cv::stereoCalibrate refining everything; fills the RMS reprojection and epipolar
/// errors and the fitted angle model. Throws std::invalid_argument when there are fewer
/// than min_pairs pairs or the observations are inconsistent.
StereoCalibration calibrate_stereo(const ChessboardObservations& obs, int min_pairs = 3);

}  // namespace mealassist::stereo
