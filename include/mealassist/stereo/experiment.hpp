// The thesis's accuracy experiment (2.4) on a simulated camera pair, the simulated chessboard
// calibration that precedes it, and chessboard corner-spacing statistics for real pairs.
// Pure and deterministic: every random draw comes from the seed.
#pragma once

#include <cstdint>
#include <vector>

#include "mealassist/stereo/calibration.hpp"
#include "mealassist/stereo/model.hpp"

namespace mealassist::stereo {

/// Detection noise model of the simulation.
struct SimulatedDetection {
  double noise_px = 0.25;  ///< Gaussian sigma per pixel coordinate, per frame
  bool quantize = true;    ///< round each frame's detection to whole pixels
  int frames = 16;         ///< frames averaged per point (a static target at 30 fps)
};

/// Chessboard views for a simulated calibration: random poses of the board in front of the
/// rig, every corner visible in both images, corners with `noise_px` Gaussian noise (no
/// quantisation: a corner detector with sub-pixel refinement, about 0.1 px).
struct SimulatedCalibrationConfig {
  int views = 30;
  int board_cols = 9;
  int board_rows = 6;
  double square_mm = 25.0;
  double noise_px = 0.1;  ///< corner detection noise (sub-pixel refined corners)
  double min_z_mm = 350.0;
  double max_z_mm = 900.0;
  double max_tilt_deg = 35.0;
  std::uint64_t seed = 1;
};

ChessboardObservations simulate_chessboard_views(const StereoCalibration& truth,
                                                 const SimulatedCalibrationConfig& config);

/// The thesis's wall grid: rows x cols intersections at spacing_mm, centred on the rig's
/// Z axis, parallel to the X-Y plane, at each distance in z_mm.
struct GridExperimentConfig {
  int rows = 4;
  int cols = 7;
  double spacing_mm = 40.0;
  std::vector<double> z_mm{400, 500, 600, 700, 800};
  SimulatedDetection detection;
  std::uint64_t seed = 2;
};

/// One grid intersection seen by the simulated pair (the averaged detections).
struct GridObservation {
  CameraPointMm truth_mm;
  PixelPoint left, right;
};

/// The observations at one distance. Points not inside both images are left out (as in
/// the thesis at Z = 400 and 500 mm).
struct GridObservations {
  double z_mm = 0;
  int points_total = 0;
  std::vector<GridObservation> points;
};

std::vector<GridObservations> simulate_grid(const StereoCalibration& truth,
                                            const GridExperimentConfig& config);

/// One measured grid point.
struct GridPointResult {
  CameraPointMm truth_mm;
  StereoMeasurement measured;
};

/// Error statistics of one axis (absolute errors, mm).
struct AxisError {
  double mean_mm = 0;
  double worst_mm = 0;
};

/// The thesis's table row: one distance, one model.
struct GridDistanceResult {
  double z_mm = 0;
  int points_total = 0;
  int points_measured = 0;  ///< triangulated with status kOk
  AxisError x, y, z;
  std::vector<GridPointResult> points;
  /// Worst |error| of any axis as a percentage of z_mm.
  double worst_percent_of_z() const;
};

std::vector<GridDistanceResult> evaluate_grid(const StereoModel& model,
                                              const std::vector<GridObservations>& observations);

/// Spacing of adjacent chessboard corners (horizontal and vertical neighbours) triangulated
/// by a model, against the true square size.
struct SpacingStats {
  int spacings = 0;              ///< adjacent pairs measured
  int corners_failed = 0;        ///< corners whose triangulation failed
  double mean_mm = 0;            ///< mean spacing
  double mean_abs_error_mm = 0;  ///< mean |spacing - square|
  double rms_error_mm = 0;       ///< RMS of (spacing - square)
  double worst_error_mm = 0;     ///< max |spacing - square|
  double mean_epipolar_px = 0;   ///< mean epipolar residual of the corners
};

/// Accumulates spacing samples; `merge` combines per-pair statistics into a total.
class SpacingAccumulator {
 public:
  void add_board(const StereoModel& model, const std::vector<PixelPoint>& left,
                 const std::vector<PixelPoint>& right, int cols, int rows, double square_mm);
  SpacingStats stats() const;

 private:
  int n_ = 0, failed_ = 0, corners_ = 0;
  double square_ = 0, sum_ = 0, sum_abs_ = 0, sum_sq_ = 0, worst_ = 0, sum_epi_ = 0;
};

}  // namespace mealassist::stereo
