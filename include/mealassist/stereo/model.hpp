// Stereo triangulation models behind one interface: two pixel positions (left and right
// image) in, a 3D point in the rig frame (types.hpp) out, with residuals.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "mealassist/stereo/calibration.hpp"
#include "mealassist/stereo/types.hpp"

namespace mealassist::stereo {

/// A stereo measurement model. Implementations are immutable and thread-compatible.
class StereoModel {
 public:
  virtual ~StereoModel() = default;
  virtual std::string name() const = 0;
  /// Triangulates one left/right correspondence (observed, distorted pixels).
  virtual StereoMeasurement triangulate(PixelPoint left, PixelPoint right) const = 0;
  /// The forward model: where a rig-frame point appears in both images (distorted pixels).
  virtual StereoProjection project(CameraPointMm point_rig_mm) const = 0;
};

/// OpenCV's pinhole + distortion model: undistort both pixels, intersect the rays (the
/// midpoint of their closest approach), express the point in the rig frame.
class PinholeStereoModel final : public StereoModel {
 public:
  explicit PinholeStereoModel(const StereoCalibration& calib);
  std::string name() const override { return "pinhole"; }
  StereoMeasurement triangulate(PixelPoint left, PixelPoint right) const override;
  StereoProjection project(CameraPointMm point_rig_mm) const override;

 private:
  CameraIntrinsics left_, right_;
  std::array<double, 9> R_rig_left_{};          // rig <- left camera
  std::array<double, 9> R_rig_right_{};         // rig <- right camera
  std::array<double, 3> c_left_{}, c_right_{};  // optical centres, rig frame
};

/// How the angle model turns pixels into angles.
struct AngleModelOptions {
  /// Remove the lens distortion (with the calibration's lens model) before pixels become
  /// angles (thesis 2.3.1). false = the raw pixel goes into 2.1 / 2.2.
  bool correct_distortion = true;
  /// true: the exact pinhole angle (atan of the normalized coordinate, rotated by
  /// theta0/phi0/roll); false: the thesis's linear 2.1 / 2.2 (roll ignored).
  bool exact_angles = true;
};

/// The thesis's angle model (2.1-2.7) in the rig frame: each pixel becomes the angles theta
/// (in the X-Z plane, from -X) and phi (from +Y); then with cot = 1/tan
///   Z = L / (cot theta2 - cot theta1)      (= 2.5: tan1 tan2 / (tan1 - tan2) * L)
///   X = -L/2 - Z cot theta1                 (= 2.6: (tan1 + tan2) / (2 (tan2 - tan1)) * L)
///   Y = Z cot phi1 / sin theta1             (= 2.7)
/// written with cot so that theta = 90 deg (tan infinite) needs no special case.
class AngleStereoModel final : public StereoModel {
 public:
  /// params: the angle model; calib: supplies the lens (distortion) of each camera.
  AngleStereoModel(const AngleModelParams& params, const StereoCalibration& calib,
                   AngleModelOptions options = {});
  std::string name() const override;
  StereoMeasurement triangulate(PixelPoint left, PixelPoint right) const override;
  StereoProjection project(CameraPointMm point_rig_mm) const override;

  /// The thesis's angles of one pixel (degrees): camera 1 = right, camera 2 = left.
  /// False when the pixel cannot be converted (outside the lens model).
  bool pixel_to_angles(int camera, PixelPoint pixel, double& theta_deg, double& phi_deg) const;

 private:
  struct Cam {
    AngleCameraParams p;
    CameraIntrinsics lens;
    double fx = 0, fy = 0;      // from alpha, beta
    std::array<double, 9> R{};  // rig <- camera
    double cx_rig_mm = 0;       // optical centre X (Y = Z = 0)
  };
  bool ray(const Cam& c, PixelPoint px, std::array<double, 3>& dir) const;
  bool forward(const Cam& c, CameraPointMm p, PixelPoint& px) const;
  AngleModelParams params_;
  AngleModelOptions options_;
  Cam cam1_, cam2_;  // right, left
};

/// Which model a user asked for.
enum class ModelKind {
  kPinhole,      ///< calibrated pinhole + distortion
  kAngle,        ///< angle model, fitted, distortion corrected, exact angles
  kAngleThesis,  ///< angle model as in the thesis: linear 2.1/2.2, no distortion correction
};

const char* to_string(ModelKind kind);
/// "pinhole", "angle" or "angle-uncorrected" (the names to_string gives); nullopt otherwise.
std::optional<ModelKind> model_kind_from_string(std::string_view name);
std::unique_ptr<StereoModel> make_model(ModelKind kind, const StereoCalibration& calib);

}  // namespace mealassist::stereo
