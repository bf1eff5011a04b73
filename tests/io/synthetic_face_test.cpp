// The synthetic face renderer: its drawing agrees with its ground truth.
#include "mealassist/io/synthetic_face.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>

#include "mealassist/common/error.hpp"

namespace {

using namespace mealassist;

cv::Vec3b at(const cv::Mat& m, cv::Point2d p) {
  return m.at<cv::Vec3b>(static_cast<int>(std::lround(p.y)), static_cast<int>(std::lround(p.x)));
}
int red(const cv::Vec3b& v) { return v[2]; }

TEST(SyntheticFace, DrawsSkinNostrilsAndMouthWhereTheTruthSaysTheyAre) {
  io::SyntheticFaceParams p;
  p.mouth_open = 1.0;
  const io::SyntheticFace f = io::render_synthetic_face(p);
  ASSERT_EQ(f.bgr.cols, 640);
  ASSERT_EQ(f.bgr.rows, 480);
  ASSERT_EQ(f.bgr.type(), CV_8UC3);
  // Cheek: exactly the skin colour.
  EXPECT_EQ(at(f.bgr, {320 + 70, 240 + 20}), cv::Vec3b(70, 100, 150));
  // Nostril and open-mouth centres are dark.
  EXPECT_LT(red(at(f.bgr, f.truth.nostril_left)), 60);
  EXPECT_LT(red(at(f.bgr, f.truth.nostril_right)), 60);
  EXPECT_LT(red(at(f.bgr, f.truth.mouth_centre)), 60);
  EXPECT_TRUE(f.truth.mouth_open);
  EXPECT_GT(f.truth.mouth_inside_area_px, 1000);
  // Geometry: nostrils level, 30 px apart (0.15 of the width), mouth below them.
  EXPECT_NEAR(f.truth.nostril_right.x - f.truth.nostril_left.x, 30.0, 1e-9);
  EXPECT_NEAR(f.truth.nostril_right.y, f.truth.nostril_left.y, 1e-9);
  EXPECT_GT(f.truth.mouth_centre.y, f.truth.nostril_centre.y + 20);
  EXPECT_LT(f.truth.eye_left.y, f.truth.nostril_centre.y - 40);
  // The box is the face ellipse's: just inside is skin, just outside is the wall.
  const cv::Rect2d& b = f.truth.face_box;
  EXPECT_NEAR(b.width, 200.0, 1e-9);
  EXPECT_NEAR(b.height, 260.0, 1e-9);
  EXPECT_EQ(at(f.bgr, {b.x + 2, 240}), cv::Vec3b(70, 100, 150));
  EXPECT_EQ(at(f.bgr, {b.x - 2, 240}), cv::Vec3b(120, 90, 70));
  EXPECT_EQ(at(f.bgr, {320, b.y + b.height + 2}), cv::Vec3b(120, 90, 70));
}

TEST(SyntheticFace, ClosedMouthShowsLipsAtTheMouthCentreNotACavity) {
  io::SyntheticFaceParams p;
  p.mouth_open = 0.0;
  const auto f = io::render_synthetic_face(p);
  EXPECT_FALSE(f.truth.mouth_open);
  EXPECT_EQ(f.truth.mouth_inside_area_px, 0.0);
  // 4 px above the centre line: lip colour.
  EXPECT_EQ(at(f.bgr, f.truth.mouth_centre + cv::Point2d(0, -4)), cv::Vec3b(62, 62, 150));
  p.mouth_open = io::kSyntheticMouthOpenFrom;
  EXPECT_TRUE(io::render_synthetic_face(p).truth.mouth_open);
}

TEST(SyntheticFace, TiltTurnsTheFeaturesAboutTheFaceCentre) {
  io::SyntheticFaceParams p;
  const auto up = io::render_synthetic_face(p).truth;
  p.tilt_deg = 30.0;
  const auto t = io::render_synthetic_face(p).truth;
  const double a = 30.0 * M_PI / 180.0;
  const cv::Point2d c(320, 240), d = up.nostril_left - c;
  const cv::Point2d want(c.x + d.x * std::cos(a) - d.y * std::sin(a),
                         c.y + d.x * std::sin(a) + d.y * std::cos(a));
  EXPECT_NEAR(t.nostril_left.x, want.x, 1e-9);
  EXPECT_NEAR(t.nostril_left.y, want.y, 1e-9);
  const cv::Point2d axis = t.nostril_right - t.nostril_left;
  EXPECT_NEAR(std::atan2(axis.y, axis.x), a, 1e-9);
  // Box of a tilted ellipse is wider than the upright one.
  EXPECT_GT(t.face_box.width, up.face_box.width);
  EXPECT_LT(t.face_box.height, up.face_box.height);
}

TEST(SyntheticFace, PitchDownMovesFeaturesDownAndCloser) {
  io::SyntheticFaceParams p;
  const auto up = io::render_synthetic_face(p).truth;
  p.pitch_deg = 30.0;
  const auto down = io::render_synthetic_face(p).truth;
  EXPECT_GT(down.nostril_centre.y, up.nostril_centre.y + 20);
  EXPECT_LT(down.nostril_centre.y - down.eye_left.y, up.nostril_centre.y - up.eye_left.y);
}

TEST(SyntheticFace, BrightnessScalesEveryColour) {
  io::SyntheticFaceParams p;
  p.brightness = 0.5;
  const auto f = io::render_synthetic_face(p);
  EXPECT_EQ(at(f.bgr, {390, 260}), cv::Vec3b(35, 50, 75));
  EXPECT_EQ(at(f.bgr, {5, 5}), cv::Vec3b(60, 45, 35));
}

TEST(SyntheticFace, SeveralFacesOnOneCanvas) {
  cv::Mat canvas(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
  io::SyntheticFaceParams a, b;
  a.centre_x_px = 160;
  a.face_width_px = 120;
  b.centre_x_px = 480;
  const auto ta = io::draw_synthetic_face(canvas, a);
  const auto tb = io::draw_synthetic_face(canvas, b);
  EXPECT_LT(red(at(canvas, ta.nostril_left)), 60);
  EXPECT_LT(red(at(canvas, tb.nostril_right)), 60);
  EXPECT_NEAR(ta.nostril_right.x - ta.nostril_left.x, 18.0, 1e-9);
}

TEST(SyntheticFace, BadParametersAndCanvasesThrow) {
  io::SyntheticFaceParams p;
  p.face_width_px = 0;
  EXPECT_THROW(io::render_synthetic_face(p), ConfigError);
  p = {};
  p.mouth_open = 1.5;
  EXPECT_THROW(io::render_synthetic_face(p), ConfigError);
  p = {};
  p.centre_x_px = std::nan("");
  EXPECT_THROW(io::render_synthetic_face(p), ConfigError);
  p = {};
  p.brightness = -1;
  EXPECT_THROW(io::render_synthetic_face(p), ConfigError);
  EXPECT_THROW(io::render_synthetic_face({}, cv::Size(0, 10)), ConfigError);
  cv::Mat grey(100, 100, CV_8UC1);
  EXPECT_THROW(io::draw_synthetic_face(grey, {}), IoError);
  cv::Mat empty;
  EXPECT_THROW(io::draw_synthetic_face(empty, {}), IoError);
}

TEST(SyntheticFace, RenderingIsDeterministic) {
  io::SyntheticFaceParams p;
  p.tilt_deg = 13;
  p.mouth_open = 0.4;
  const auto a = io::render_synthetic_face(p), b = io::render_synthetic_face(p);
  EXPECT_EQ(cv::norm(a.bgr, b.bgr, cv::NORM_INF), 0.0);
}

}  // namespace
