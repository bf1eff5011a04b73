#include "mealassist/stereo/model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "test_rigs.hpp"

namespace mealassist::stereo {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

double dist3(CameraPointMm a, CameraPointMm b) {
  return std::sqrt((a.x_mm - b.x_mm) * (a.x_mm - b.x_mm) + (a.y_mm - b.y_mm) * (a.y_mm - b.y_mm) +
                   (a.z_mm - b.z_mm) * (a.z_mm - b.z_mm));
}

bool in_image(const CameraIntrinsics& c, PixelPoint p) {
  return p.x_px >= 0 && p.y_px >= 0 && p.x_px <= c.width_px - 1 && p.y_px <= c.height_px - 1;
}

// Projects seeded random points (Z = 300..1000 mm, spread wider than the field of view),
// keeps those seen by both cameras, triangulates them back. Checks the kept points cover
// the whole image and every one comes back.
void expect_round_trip(const StereoModel& model, const StereoCalibration& rig, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0), zd(300.0, 1000.0);
  double min_x_right = 1e9, max_x_left = -1e9, min_y = 1e9, max_y = -1e9;
  int kept = 0;
  double worst = 0;
  for (int i = 0; i < 20000; ++i) {
    const double z = zd(rng);
    const CameraPointMm p{u(rng) * 0.75 * z, u(rng) * 0.5 * z, z};
    const StereoProjection pr = model.project(p);
    if (!pr.visible || !in_image(rig.left, pr.left) || !in_image(rig.right, pr.right)) continue;
    ++kept;
    min_x_right = std::min(min_x_right, pr.right.x_px);
    max_x_left = std::max(max_x_left, pr.left.x_px);
    min_y = std::min({min_y, pr.left.y_px, pr.right.y_px});
    max_y = std::max({max_y, pr.left.y_px, pr.right.y_px});
    const StereoMeasurement m = model.triangulate(pr.left, pr.right);
    ASSERT_TRUE(m.ok()) << model.name() << " at " << p.x_mm << "," << p.y_mm << "," << p.z_mm
                        << ": " << to_string(m.status);
    worst = std::max(worst, dist3(m.point_rig_mm, p) / z);
    EXPECT_LT(m.reprojection_px, 1e-6);
    EXPECT_LT(m.epipolar_px, 1e-6);
  }
  EXPECT_GT(kept, 2000) << model.name();
  EXPECT_LT(worst, 1e-9) << model.name() << ": worst relative round-trip error";
  // The kept points reach every border of the common field of view: the right border of the
  // left image, the left border of the right image, top and bottom.
  EXPECT_LT(min_x_right, 25.0);
  EXPECT_GT(max_x_left, rig.left.width_px - 26.0);
  EXPECT_LT(min_y, 25.0);
  EXPECT_GT(max_y, rig.left.height_px - 26.0);
}

TEST(StereoRoundTrip, PinholeModelReturnsProjectedPointsOverTheFieldOfView) {
  const StereoCalibration rig = thesis_hardware();
  expect_round_trip(PinholeStereoModel(rig), rig, 1);
  const StereoCalibration tilted = testing::tilted_rig();
  expect_round_trip(PinholeStereoModel(tilted), tilted, 2);
}

TEST(StereoRoundTrip, AngleModelReturnsProjectedPointsOverTheFieldOfView) {
  const StereoCalibration rig = thesis_hardware();
  expect_round_trip(AngleStereoModel(rig.angle, rig), rig, 3);
  const StereoCalibration tilted = testing::tilted_rig();
  expect_round_trip(AngleStereoModel(tilted.angle, tilted), tilted, 4);
}

TEST(StereoRoundTrip, ThesisLinearModelInvertsItsOwnForwardModel) {
  const StereoCalibration rig = thesis_hardware();
  const AngleStereoModel m(thesis_linear_params(rig), rig, {false, false});
  for (double z = 300; z <= 1000; z += 100)
    for (double x = -150; x <= 150; x += 50)
      for (double y = -100; y <= 100; y += 50) {
        const StereoProjection pr = m.project({x, y, z});
        if (!in_image(rig.left, pr.left) || !in_image(rig.right, pr.right)) continue;
        const StereoMeasurement r = m.triangulate(pr.left, pr.right);
        ASSERT_TRUE(r.ok());
        EXPECT_NEAR(r.point_rig_mm.x_mm, x, 1e-8);
        EXPECT_NEAR(r.point_rig_mm.y_mm, y, 1e-8);
        EXPECT_NEAR(r.point_rig_mm.z_mm, z, 1e-8);
      }
}

TEST(StereoModels, FittedAngleModelAgreesWithPinholeModelOnTheSamePixels) {
  // One calibration, two models: the same pixel pair gives the same point.
  const StereoCalibration rig = testing::tilted_rig();
  const PinholeStereoModel pin(rig);
  const AngleStereoModel ang(rig.angle, rig);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0), zd(300.0, 1000.0);
  int n = 0;
  for (int i = 0; i < 5000; ++i) {
    const double z = zd(rng);
    const StereoProjection pr = pin.project({u(rng) * 0.5 * z, u(rng) * 0.4 * z, z});
    if (!in_image(rig.left, pr.left) || !in_image(rig.right, pr.right)) continue;
    const StereoMeasurement a = pin.triangulate(pr.left, pr.right);
    const StereoMeasurement b = ang.triangulate(pr.left, pr.right);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_LT(dist3(a.point_rig_mm, b.point_rig_mm), 1e-7 * z);
    ++n;
  }
  EXPECT_GT(n, 500);
}

TEST(StereoFrame, AxesPointLeftUpForward) {
  // Documented frame: X toward the left camera, Y up, Z forward, origin between the cameras.
  const StereoCalibration rig = thesis_hardware();
  const PinholeStereoModel m(rig);
  const StereoProjection centre = m.project({0, 0, 600});
  const StereoProjection left = m.project({100, 0, 600});  // +X: toward the left camera
  const StereoProjection up = m.project({0, 100, 600});    // +Y: up
  EXPECT_LT(left.left.x_px, centre.left.x_px);             // appears further left in the image
  EXPECT_LT(left.right.x_px, centre.right.x_px);
  EXPECT_LT(up.left.y_px, centre.left.y_px);  // appears higher in the image
  // The left camera sees a point in front of the origin right of its centre, and vice versa.
  EXPECT_GT(centre.left.x_px, 320.0);
  EXPECT_LT(centre.right.x_px, 320.0);
  // A point straight in front of the left camera (X = +L/2) is near its image centre
  // (theta02 = 90.57 deg turns it slightly toward +X, i.e. the point appears right of centre).
  const StereoProjection front_left = m.project({232.28 / 2, 0, 600});
  EXPECT_NEAR(front_left.left.x_px, 320.0 + std::tan(0.57 * kDeg) * rig.left.fx_px, 0.5);
}

// The thesis's own formulas, literally (tan form), with the angles the model computes from the
// forward projection's pixels.
TEST(ThesisFormulas, Equations25To27RecoverTheProjectedPoint) {
  const StereoCalibration rig = thesis_hardware();
  const AngleStereoModel m(rig.angle, rig);
  const double L = rig.angle.baseline_mm;
  int n = 0;
  for (double z = 300; z <= 1000; z += 140)
    for (double x = -210; x <= 210; x += 35)
      for (double y = -150; y <= 150; y += 50) {
        const StereoProjection pr = m.project({x, y, z});
        if (!in_image(rig.left, pr.left) || !in_image(rig.right, pr.right)) continue;
        double t1, p1, t2, p2;
        ASSERT_TRUE(m.pixel_to_angles(1, pr.right, t1, p1));  // camera 1 = right
        ASSERT_TRUE(m.pixel_to_angles(2, pr.left, t2, p2));   // camera 2 = left
        // Angles of the rays to the point (theta from -X in the X-Z plane, phi from +Y).
        EXPECT_NEAR(t1, std::atan2(z, -(x + L / 2)) / kDeg, 1e-9);
        EXPECT_NEAR(t2, std::atan2(z, -(x - L / 2)) / kDeg, 1e-9);
        EXPECT_NEAR(p1, std::atan2(std::hypot(x + L / 2, z), y) / kDeg, 1e-9);
        if (std::abs(t1 - 90) < 1e-3 || std::abs(t2 - 90) < 1e-3) continue;  // tan infinite
        const double tan1 = std::tan(t1 * kDeg), tan2 = std::tan(t2 * kDeg);
        const double Z = tan1 * tan2 / (tan1 - tan2) * L;          // (2.5)
        const double X = (tan1 + tan2) / (2 * (tan2 - tan1)) * L;  // (2.6)
        const double Y =
            tan2 / (std::tan(p1 * kDeg) * std::cos(t1 * kDeg) * (tan1 - tan2)) * L;  // (2.7)
        EXPECT_NEAR(Z, z, 1e-7 * z);
        EXPECT_NEAR(X, x, 1e-7 * z);
        EXPECT_NEAR(Y, y, 1e-7 * z);
        const StereoMeasurement r = m.triangulate(pr.left, pr.right);
        ASSERT_TRUE(r.ok());
        EXPECT_NEAR(r.point_rig_mm.z_mm, Z, 1e-7 * z);
        ++n;
      }
  EXPECT_GT(n, 100);
}

TEST(ThesisFormulas, LinearPixelToAngleIsEquations21And22) {
  const StereoCalibration rig = thesis_hardware();
  AngleModelParams p = thesis_linear_params(rig);
  const AngleStereoModel m(p, rig, {false, false});
  for (double x : {0.0, 100.0, 320.0, 555.5, 639.0})
    for (double y : {0.0, 240.0, 479.0}) {
      double theta, phi;
      ASSERT_TRUE(m.pixel_to_angles(1, {x, y}, theta, phi));
      const auto& c = p.camera1;
      EXPECT_NEAR(theta, (c.theta0_deg + c.alpha_deg / 2) - x / 640.0 * c.alpha_deg,
                  1e-9);                                                               // (2.1)
      EXPECT_NEAR(phi, (c.phi0_deg - c.beta_deg / 2) + y / 480.0 * c.beta_deg, 1e-9);  // (2.2)
    }
}

TEST(StereoDegenerate, NonFiniteOrOutsidePixelsGiveAnErrorStatus) {
  const StereoCalibration rig = thesis_hardware();
  for (ModelKind k : {ModelKind::kPinhole, ModelKind::kAngle, ModelKind::kAngleThesis}) {
    const auto m = make_model(k, rig);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double inf = std::numeric_limits<double>::infinity();
    EXPECT_EQ(m->triangulate({nan, 100}, {200, 100}).status, TriangulationStatus::kInvalidInput);
    EXPECT_EQ(m->triangulate({300, 100}, {200, inf}).status, TriangulationStatus::kInvalidInput);
    EXPECT_EQ(m->triangulate({-5, 100}, {200, 100}).status, TriangulationStatus::kOutsideImage);
    EXPECT_EQ(m->triangulate({300, 100}, {200, 480}).status, TriangulationStatus::kOutsideImage);
  }
}

TEST(StereoDegenerate, ZeroOrNegativeDisparityIsRejected) {
  const StereoCalibration rig = thesis_hardware();
  for (ModelKind k : {ModelKind::kPinhole, ModelKind::kAngle, ModelKind::kAngleThesis}) {
    const auto m = make_model(k, rig);
    const StereoProjection pr = m->project({20, 10, 600});
    ASSERT_TRUE(m->triangulate(pr.left, pr.right).ok());
    // Swapped images: the rays diverge (they would meet behind the cameras).
    const StereoMeasurement swapped = m->triangulate(pr.right, pr.left);
    EXPECT_EQ(swapped.status, TriangulationStatus::kNonPositiveDisparity) << m->name();
    // The same pixel in both: these cameras converge by 0.08 deg only, the rays meet behind.
    EXPECT_EQ(m->triangulate({320, 240}, {320, 240}).status,
              TriangulationStatus::kNonPositiveDisparity)
        << m->name();
  }
}

TEST(StereoDegenerate, PointsBehindTheCamerasAreNotVisible) {
  const StereoCalibration rig = thesis_hardware();
  for (ModelKind k : {ModelKind::kPinhole, ModelKind::kAngle}) {
    const auto m = make_model(k, rig);
    EXPECT_FALSE(m->project({0, 0, -500}).visible);
    EXPECT_FALSE(m->project({0, 0, 0}).visible);
  }
  // An angle model whose camera looks backwards past 90 deg of pitch: its rays point behind.
  AngleModelParams p = rig.angle;
  p.camera1.phi0_deg = 190.0;  // optical axis tipped over, pointing backwards
  const AngleStereoModel back(p, rig);
  const StereoMeasurement m = back.triangulate({320, 240}, {300, 240});
  EXPECT_EQ(m.status, TriangulationStatus::kBehindCamera);
}

TEST(StereoDegenerate, RandomPixelPairsNeverGiveNonFiniteOutput) {
  const StereoCalibration rig = testing::tilted_rig();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-100.0, 740.0);
  for (ModelKind k : {ModelKind::kPinhole, ModelKind::kAngle, ModelKind::kAngleThesis}) {
    const auto m = make_model(k, rig);
    int ok = 0, failed = 0;
    for (int i = 0; i < 20000; ++i) {
      const StereoMeasurement r = m->triangulate({u(rng), u(rng)}, {u(rng), u(rng)});
      ASSERT_TRUE(std::isfinite(r.point_rig_mm.x_mm) && std::isfinite(r.point_rig_mm.y_mm) &&
                  std::isfinite(r.point_rig_mm.z_mm) && std::isfinite(r.reprojection_px) &&
                  std::isfinite(r.epipolar_px));
      if (r.ok()) {
        ++ok;
        EXPECT_GT(r.point_rig_mm.z_mm, 0.0);
      } else {
        ++failed;
        EXPECT_EQ(r.point_rig_mm.z_mm, 0.0);
      }
    }
    EXPECT_GT(ok, 100) << m->name();
    EXPECT_GT(failed, 100) << m->name();
  }
}

TEST(StereoResiduals, AVerticalMismatchShowsAsEpipolarError) {
  const StereoCalibration rig = testing::tilted_rig();
  for (ModelKind k : {ModelKind::kPinhole, ModelKind::kAngle}) {
    const auto m = make_model(k, rig);
    const StereoProjection pr = m->project({-30, 40, 650});
    const StereoMeasurement good = m->triangulate(pr.left, pr.right);
    const StereoMeasurement bad = m->triangulate(pr.left, {pr.right.x_px, pr.right.y_px + 4.0});
    ASSERT_TRUE(good.ok() && bad.ok());
    EXPECT_LT(good.epipolar_px, 1e-6);
    EXPECT_NEAR(bad.epipolar_px, 4.0, 0.6) << m->name();
    EXPECT_GT(bad.reprojection_px, 1.5) << m->name();
  }
}

TEST(ModelKinds, NamesRoundTripAndUnknownNamesAreRejected) {
  for (ModelKind k : {ModelKind::kPinhole, ModelKind::kAngle, ModelKind::kAngleThesis}) {
    EXPECT_EQ(model_kind_from_string(to_string(k)), k);
    EXPECT_EQ(make_model(k, thesis_hardware())->name(), to_string(k));
  }
  EXPECT_FALSE(model_kind_from_string("fisheye").has_value());
  EXPECT_FALSE(model_kind_from_string("").has_value());
}

TEST(LensModel, UndistortInvertsDistortOverTheImage) {
  const StereoCalibration rig = testing::tilted_rig();
  for (const CameraIntrinsics* c : {&rig.left, &rig.right})
    for (double x = -0.5; x <= 639.5; x += 16)
      for (double y = -0.5; y <= 479.5; y += 16) {
        NormalizedPoint n;
        ASSERT_TRUE(pixel_to_normalized(*c, {x, y}, n)) << x << "," << y;
        const PixelPoint back = normalized_to_pixel(*c, n);
        EXPECT_NEAR(back.x_px, x, 1e-7);
        EXPECT_NEAR(back.y_px, y, 1e-7);
      }
}

}  // namespace
}  // namespace mealassist::stereo

// A lens model that folds near the corners (large negative k3, as a few-frame calibration of
// a wide webcam gives): the calibration is kept, the middle of the image triangulates, and
// pixels past the fold are reported outside the valid region instead of folded back.
TEST(LensFold, FoldingCornersAreOutsideTheValidRegionNotARefusal) {
  using namespace mealassist::stereo;
  StereoCalibration c = thesis_hardware();
  for (CameraIntrinsics* cam : {&c.left, &c.right}) cam->distortion = {0.05, -0.1, 0.0, 0.0, -2.5};
  const LensFold fold = lens_fold(c.left.distortion);
  ASSERT_TRUE(std::isfinite(fold.ideal_radius));
  // The image corner lies past the fold.
  const double corner_r =
      std::hypot((0 - c.left.cx_px) / c.left.fx_px, (0 - c.left.cy_px) / c.left.fy_px);
  ASSERT_GT(corner_r, fold.distorted_radius);
  EXPECT_TRUE(check_calibration(c).ok()) << check_calibration(c).what;
  NormalizedPoint ideal;
  EXPECT_FALSE(pixel_to_normalized(c.left, {0.0, 0.0}, ideal));
  EXPECT_TRUE(pixel_to_normalized(c.left, {c.left.cx_px, c.left.cy_px}, ideal));
  // Inside the valid region the inverse is exact; at the corner triangulation says why not.
  const NormalizedPoint p{0.2, -0.1};
  ASSERT_TRUE(undistort(c.left.distortion, distort(c.left.distortion, p), ideal));
  EXPECT_NEAR(ideal.x, p.x, 1e-9);
  EXPECT_NEAR(ideal.y, p.y, 1e-9);
  PinholeStereoModel m(c);
  EXPECT_EQ(m.triangulate({0.0, 0.0}, {5.0, 0.0}).status, TriangulationStatus::kOutsideImage);
}

TEST(LensFold, AModelThatFoldsInTheMiddleIsRefused) {
  using namespace mealassist::stereo;
  StereoCalibration c = thesis_hardware();
  c.left.distortion = {-0.9, 0.0, 0.0, 0.0, -400.0};
  const CalibrationProblem p = check_calibration(c);
  EXPECT_FALSE(p.ok());
  EXPECT_EQ(p.field, "D_left");
}
