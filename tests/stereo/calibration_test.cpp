#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "mealassist/stereo/experiment.hpp"
#include "test_rigs.hpp"

namespace mealassist::stereo {
namespace {

TEST(AngleModelFit, ThesisHardwareGivesBackTheThesisParameters) {
  const StereoCalibration rig = thesis_hardware();
  const AngleModelParams& a = rig.angle;
  EXPECT_NEAR(a.baseline_mm, 232.28, 1e-9);
  EXPECT_NEAR(a.camera1.theta0_deg, 90.49, 1e-9);  // right camera
  EXPECT_NEAR(a.camera2.theta0_deg, 90.57, 1e-9);  // left camera
  EXPECT_NEAR(a.camera1.phi0_deg, 90.0, 1e-9);
  EXPECT_NEAR(a.camera2.phi0_deg, 90.0, 1e-9);
  EXPECT_NEAR(a.camera1.roll_deg, 0.0, 1e-9);
  // The pinhole view angles are narrower than the (barrel-distorted) image's view angles,
  // which are the thesis's alpha and beta.
  EXPECT_LT(a.camera1.alpha_deg, 51.48);
  const AngleModelParams lin = thesis_linear_params(rig);
  EXPECT_NEAR(lin.camera1.alpha_deg, 51.48, 0.05);
  EXPECT_NEAR(lin.camera2.beta_deg, 39.30, 0.05);
}

TEST(AngleModelFit, RecoversYawPitchRollOfAYawOnlyRigExactly) {
  AngleModelParams p;
  p.baseline_mm = 150;
  p.width_px = 800;
  p.height_px = 600;
  p.camera1 = {60.0, 47.0, 93.1, 90.0, 0.0, 410.0, 290.0};
  p.camera2 = {61.0, 46.0, 87.2, 90.0, 0.0, 395.0, 305.0};
  const StereoCalibration c = calibration_from_angle_model(p, {}, {});
  for (const auto& [fit, want] :
       {std::pair{c.angle.camera1, p.camera1}, std::pair{c.angle.camera2, p.camera2}}) {
    EXPECT_NEAR(fit.alpha_deg, want.alpha_deg, 1e-9);
    EXPECT_NEAR(fit.beta_deg, want.beta_deg, 1e-9);
    EXPECT_NEAR(fit.theta0_deg, want.theta0_deg, 1e-9);
    EXPECT_NEAR(fit.phi0_deg, want.phi0_deg, 1e-9);
    EXPECT_NEAR(fit.centre_x_px, want.centre_x_px, 1e-9);
  }
  EXPECT_NEAR(c.angle.baseline_mm, 150.0, 1e-9);
}

TEST(RigFrame, OriginIsMidwayAndXPointsToTheLeftCamera) {
  const StereoCalibration c = testing::tilted_rig();
  const RigFrame f = rig_frame(c);
  // Left camera centre (left frame origin) in the rig: (+L/2, 0, 0).
  const auto& R = f.R_rig_from_left;
  const auto& o = f.origin_left_mm;
  const double lx = -(R[0] * o[0] + R[1] * o[1] + R[2] * o[2]);
  const double ly = -(R[3] * o[0] + R[4] * o[1] + R[5] * o[2]);
  const double lz = -(R[6] * o[0] + R[7] * o[1] + R[8] * o[2]);
  EXPECT_NEAR(lx, 60.0, 1e-9);
  EXPECT_NEAR(ly, 0.0, 1e-9);
  EXPECT_NEAR(lz, 0.0, 1e-9);
}

TEST(StereoCalibrate, SimulatedChessboardViewsRecoverTheRig) {
  const StereoCalibration truth = thesis_hardware();
  SimulatedCalibrationConfig cfg;
  cfg.views = 20;
  const ChessboardObservations obs = simulate_chessboard_views(truth, cfg);
  ASSERT_EQ(obs.left.size(), 20u);
  const StereoCalibration c = calibrate_stereo(obs);
  EXPECT_EQ(c.pairs_used, 20);
  EXPECT_NEAR(c.rms_reprojection_px, 0.1 * std::sqrt(2.0), 0.03);  // the simulated noise
  EXPECT_LT(c.rms_epipolar_px, 0.3);
  EXPECT_NEAR(c.angle.baseline_mm, 232.28, 0.5);
  EXPECT_NEAR(c.left.fx_px, truth.left.fx_px, 3.0);
  EXPECT_NEAR(c.right.cy_px, truth.right.cy_px, 3.0);
  EXPECT_NEAR(c.left.distortion.k1, truth.left.distortion.k1, 0.02);
  EXPECT_NEAR(c.angle.camera1.theta0_deg, 90.49, 0.3);
  EXPECT_NEAR(c.angle.camera2.theta0_deg, 90.57, 0.3);
}

TEST(StereoCalibrate, RejectsTooFewPairsAndInconsistentObservations) {
  const StereoCalibration truth = thesis_hardware();
  SimulatedCalibrationConfig cfg;
  cfg.views = 4;
  ChessboardObservations obs = simulate_chessboard_views(truth, cfg);
  try {
    calibrate_stereo(obs, 5);
    FAIL() << "4 pairs accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("at least 5"), std::string::npos) << e.what();
  }
  obs.right.pop_back();
  EXPECT_THROW(calibrate_stereo(obs, 3), std::invalid_argument);
  obs = simulate_chessboard_views(truth, cfg);
  obs.left[1].pop_back();
  EXPECT_THROW(calibrate_stereo(obs, 3), std::invalid_argument);
}

}  // namespace
}  // namespace mealassist::stereo
