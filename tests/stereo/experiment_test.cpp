#include "mealassist/stereo/experiment.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace mealassist::stereo {
namespace {

double worst_percent(const std::vector<GridDistanceResult>& rows) {
  double w = 0;
  for (const auto& r : rows) w = std::max(w, r.worst_percent_of_z());
  return w;
}

// The thesis experiment with the `mealassist measure grid` defaults (seed 1).
class GridExperiment : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    truth_ = new StereoCalibration(thesis_hardware());
    SimulatedCalibrationConfig sim;
    sim.seed = 2;
    calib_ = new StereoCalibration(calibrate_stereo(simulate_chessboard_views(*truth_, sim)));
    GridExperimentConfig grid;
    grid.seed = 3;
    obs_ = new std::vector<GridObservations>(simulate_grid(*truth_, grid));
  }
  static void TearDownTestSuite() {
    delete truth_;
    delete calib_;
    delete obs_;
  }
  static StereoCalibration* truth_;
  static StereoCalibration* calib_;
  static std::vector<GridObservations>* obs_;
};
StereoCalibration* GridExperiment::truth_ = nullptr;
StereoCalibration* GridExperiment::calib_ = nullptr;
std::vector<GridObservations>* GridExperiment::obs_ = nullptr;

TEST(GridExperimentSeeds, CalibratedModelsStayWithinPointThreePercentOfZForEverySeed) {
  // `mealassist measure grid --seed N` for N = 1..4: a fresh simulated calibration and fresh
  // detection noise each time.
  const StereoCalibration truth = thesis_hardware();
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    SimulatedCalibrationConfig sim;
    sim.seed = 2 * seed;
    const StereoCalibration calib = calibrate_stereo(simulate_chessboard_views(truth, sim));
    GridExperimentConfig grid;
    grid.seed = 2 * seed + 1;
    const auto obs = simulate_grid(truth, grid);
    for (ModelKind k : {ModelKind::kPinhole, ModelKind::kAngle}) {
      const auto m = make_model(k, calib);
      const auto rows = evaluate_grid(*m, obs);
      ASSERT_EQ(rows.size(), 5u);
      for (const auto& r : rows) EXPECT_EQ(r.points_measured, static_cast<int>(r.points.size()));
      EXPECT_LE(worst_percent(rows), 0.3) << m->name() << ", seed " << seed;
    }
  }
}

TEST(GridExperimentSeeds, SingleQuantisedFramesAreLimitedByDisparityNotByTheModel) {
  // One whole-pixel detection per point: about +-1 px of disparity at ~190 px (Z = 800 mm),
  // so ~0.5 % of Z for any model; the pinhole and angle models stay within 0.01 % of each other.
  const StereoCalibration truth = thesis_hardware();
  const StereoCalibration calib = calibrate_stereo(simulate_chessboard_views(truth, {}));
  GridExperimentConfig grid;
  grid.detection.frames = 1;
  const auto obs = simulate_grid(truth, grid);
  const double pin = worst_percent(evaluate_grid(*make_model(ModelKind::kPinhole, calib), obs));
  const double ang = worst_percent(evaluate_grid(*make_model(ModelKind::kAngle, calib), obs));
  EXPECT_GT(pin, 0.3);
  EXPECT_LT(pin, 1.0);
  EXPECT_NEAR(pin, ang, 0.01);
}

TEST_F(GridExperiment, UncorrectedThesisModelIsFarWorse) {
  const auto cal = evaluate_grid(*make_model(ModelKind::kAngle, *calib_), *obs_);
  const auto thesis = evaluate_grid(*make_model(ModelKind::kAngleThesis, *calib_), *obs_);
  EXPECT_GT(worst_percent(thesis), 1.0);
  EXPECT_GT(worst_percent(thesis), 5 * worst_percent(cal));
}

TEST_F(GridExperiment, NearGridLosesPointsToTheFieldOfViewLikeTheThesis) {
  const auto& g = *obs_;
  EXPECT_EQ(g.front().points_total, 28);
  EXPECT_LT(g.front().points.size(), 28u);  // Z = 400: outer columns outside a camera's view
  EXPECT_EQ(g.back().points.size(), 28u);   // Z = 800: all visible
}

TEST(GridSimulation, IsDeterministicForASeedAndQuantisesSingleFrames) {
  const StereoCalibration truth = thesis_hardware();
  GridExperimentConfig cfg;
  cfg.detection.frames = 1;
  const auto a = simulate_grid(truth, cfg), b = simulate_grid(truth, cfg);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i)
    for (size_t k = 0; k < a[i].points.size(); ++k) {
      EXPECT_EQ(a[i].points[k].left.x_px, b[i].points[k].left.x_px);
      EXPECT_EQ(a[i].points[k].right.y_px, std::round(a[i].points[k].right.y_px));
    }
}

TEST(Spacing, ExactCornersGiveTheSquareSize) {
  const StereoCalibration truth = thesis_hardware();
  SimulatedCalibrationConfig cfg;
  cfg.views = 3;
  cfg.noise_px = 0.0;
  const ChessboardObservations obs = simulate_chessboard_views(truth, cfg);
  const PinholeStereoModel m(truth);
  SpacingAccumulator acc;
  for (size_t i = 0; i < obs.left.size(); ++i)
    acc.add_board(m, obs.left[i], obs.right[i], 9, 6, 25.0);
  const SpacingStats s = acc.stats();
  EXPECT_EQ(s.spacings, 3 * (8 * 6 + 9 * 5));
  EXPECT_NEAR(s.mean_mm, 25.0, 1e-6);
  EXPECT_LT(s.worst_error_mm, 1e-6);
}

}  // namespace
}  // namespace mealassist::stereo
