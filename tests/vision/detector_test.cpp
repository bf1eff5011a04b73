// The whole detector on drawn faces with exact ground truth, edge cases and presets.
// The skin / dark-blob pipeline (thesis steps 1-9) is tested here on blob_defaults() (the
// default preset's numbers with learned_alignment off, vision/presets.hpp) and thesis(): its
// row profile, dark-blob nostril candidates, mouth search rectangle and mouth area are no
// longer what DetectorConfig::defaults() runs. The default preset (learned alignment) on the
// same drawn faces: vision/align_tests.cpp.
#include "mealassist/vision/detector.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <string>

#include "mealassist/common/error.hpp"
#include "mealassist/io/image_file.hpp"
#include "mealassist/io/synthetic_face.hpp"
#include "vision/presets.hpp"

namespace {

using namespace mealassist;
using test::blob_defaults;
using vision::DetectionResult;
using vision::DetectorConfig;
using vision::Reason;

double dist(const vision::PointF& a, const cv::Point2d& b) {
  return std::hypot(a.x - b.x, a.y - b.y);
}

io::SyntheticFace face(double open = 1.0, double tilt = 0.0, double width = 200.0,
                       cv::Size size = {640, 480}) {
  io::SyntheticFaceParams p;
  p.mouth_open = open;
  p.tilt_deg = tilt;
  p.face_width_px = width;
  p.centre_x_px = size.width / 2.0;
  p.centre_y_px = size.height / 2.0;
  return io::render_synthetic_face(p, size);
}

DetectionResult run(const cv::Mat& bgr, const DetectorConfig& c = blob_defaults()) {
  vision::Detector d(c);
  return d.detect(io::view_of(bgr));
}

void expect_matches_truth(const DetectionResult& r, const io::SyntheticFaceTruth& t, double tol_px,
                          const std::string& what) {
  ASSERT_TRUE(r.nostrils_found) << what << ": " << vision::to_string(r.reason);
  EXPECT_LT(dist(r.nostril_left, t.nostril_left), tol_px) << what;
  EXPECT_LT(dist(r.nostril_right, t.nostril_right), tol_px) << what;
  EXPECT_LT(dist(r.nostril_centre, t.nostril_centre), tol_px) << what;
  // The final face rectangle holds the nostrils and lies inside the drawn face's box.
  EXPECT_TRUE(
      r.face.contains(static_cast<int>(t.nostril_centre.x), static_cast<int>(t.nostril_centre.y)))
      << what;
}

// ---- the normal case, step by step ----------------------------------------------------------

TEST(Detector, FindsFaceNostrilsAndOpenMouthOnTheDrawnFace) {
  const auto f = face(1.0);
  const DetectionResult r = run(f.bgr);
  EXPECT_EQ(r.reason, Reason::ok);
  EXPECT_EQ(r.block_px, 16);
  EXPECT_EQ(r.grid_cols, 40);
  EXPECT_EQ(r.grid_rows, 30);
  EXPECT_GT(r.skin_blocks, 100);
  ASSERT_TRUE(r.face_found);
  // Coarse rectangle from the dilated mosaic component is larger than the final one.
  EXPECT_GT(r.coarse_face.area(), r.face.area());
  EXPECT_NEAR(r.face_centroid.x, 320.0, 2.0);
  // Final rectangle is 3:4 and inside the drawn face's bounding box.
  EXPECT_NEAR(static_cast<double>(r.face.width) / r.face.height, 0.75, 0.02);
  EXPECT_GE(r.face.x, f.truth.face_box.x - 1);
  EXPECT_LE(r.face.x + r.face.width, f.truth.face_box.x + f.truth.face_box.width + 1);
  EXPECT_EQ(r.skin_median_r, 150);
  expect_matches_truth(r, f.truth, 1.0, "upright");
  EXPECT_NEAR(r.pair_distance_px, 30.0, 1.0);
  EXPECT_NEAR(r.pair_slope, 0.0, 0.02);
  ASSERT_TRUE(r.mouth_found);
  EXPECT_TRUE(r.mouth_open);
  EXPECT_LT(dist(r.mouth_centre, f.truth.mouth_centre), 2.0);
  EXPECT_NEAR(r.mouth_area_px, f.truth.mouth_inside_area_px, 0.15 * f.truth.mouth_inside_area_px);
  EXPECT_TRUE(r.mouth_box.contains(static_cast<int>(f.truth.mouth_centre.x),
                                   static_cast<int>(f.truth.mouth_centre.y)));
  EXPECT_FALSE(r.head_down);
}

TEST(Detector, RowProfileIsHighAtTheNostrilsAndLowAtTheEyes) {
  const auto f = face(1.0);
  vision::Detector d(blob_defaults());
  const DetectionResult& r = d.detect(io::view_of(f.bgr));
  ASSERT_TRUE(r.face_found);
  const auto w = d.row_profile();
  ASSERT_EQ(static_cast<int>(w.size()), r.face.height);
  const auto at = [&](double y) { return w[static_cast<std::size_t>(std::lround(y) - r.face.y)]; };
  const float nose = at(f.truth.nostril_centre.y - 10), eyes = at(f.truth.eye_left.y);
  EXPECT_GT(nose, 0.9);          // cheeks beside the nose: nearly all skin
  EXPECT_LT(eyes, nose - 0.15);  // eyes cut the row
  for (float v : w) {
    EXPECT_GE(v, 0.0f);
    EXPECT_LE(v, 1.0f);
  }
}

TEST(Detector, MouthOpenAndClosedAreTold) {
  for (double open : {0.0, 0.1}) {
    const auto f = face(open);
    const DetectionResult r = run(f.bgr);
    EXPECT_EQ(r.reason, Reason::mouth_closed) << open;
    EXPECT_FALSE(r.mouth_open) << open;
    EXPECT_TRUE(r.nostrils_found);
  }
  double last = 0.0;
  for (double open : {0.3, 0.5, 0.75, 1.0}) {
    const auto f = face(open);
    const DetectionResult r = run(f.bgr);
    EXPECT_EQ(r.reason, Reason::ok) << open;
    EXPECT_TRUE(r.mouth_open) << open;
    EXPECT_GT(r.mouth_area_norm, last) << "area grows with the opening, " << open;
    last = r.mouth_area_norm;
  }
}

TEST(Detector, OpenStateDoesNotDependOnDistance) {
  // Same face at three sizes: the normalised area stays within 20 %.
  double ref = 0.0;
  for (double w : {100.0, 200.0, 300.0}) {
    const auto f = face(0.6, 0.0, w);
    const DetectionResult r = run(f.bgr);
    ASSERT_EQ(r.reason, Reason::ok) << w;
    if (ref == 0.0) ref = r.mouth_area_norm;
    EXPECT_NEAR(r.mouth_area_norm, ref, 0.2 * ref) << w;
  }
}

// ---- tilt, head drop ---------------------------------------------------------------------

TEST(Detector, TiltedThirtyDegreesEitherWayFollowsTheTilt) {
  for (double tilt : {-30.0, -15.0, 15.0, 30.0}) {
    const auto f = face(1.0, tilt);
    const DetectionResult r = run(f.bgr);
    EXPECT_EQ(r.reason, Reason::ok) << tilt;
    expect_matches_truth(r, f.truth, 1.0, "tilt " + std::to_string(tilt));
    EXPECT_NEAR(r.mouth_search.angle_rad * 180.0 / M_PI, tilt, 1.5) << tilt;
    EXPECT_LT(dist(r.mouth_centre, f.truth.mouth_centre), 2.0) << tilt;
  }
}

TEST(Detector, ThesisPresetLosesNostrilsBeyondItsSlopeLimit) {
  // |slope| < 0.5 is 26.6 degrees: 20 degrees passes, 30 degrees does not (the default allows it).
  EXPECT_EQ(run(face(1.0, 20.0).bgr, DetectorConfig::thesis()).reason, Reason::ok);
  EXPECT_EQ(run(face(1.0, 30.0).bgr, DetectorConfig::thesis()).reason, Reason::no_nostril_pair);
  EXPECT_EQ(run(face(1.0, -30.0).bgr, DetectorConfig::thesis()).reason, Reason::no_nostril_pair);
}

TEST(Detector, HeadDownReportsNoMouth) {
  io::SyntheticFaceParams p;
  p.mouth_open = 1.0;
  p.pitch_deg = 30.0;
  const auto f = io::render_synthetic_face(p);
  const DetectionResult r = run(f.bgr);
  EXPECT_EQ(r.reason, Reason::head_down);
  EXPECT_TRUE(r.head_down);
  EXPECT_TRUE(r.nostrils_found);
  EXPECT_FALSE(r.mouth_found);
  EXPECT_FALSE(r.mouth_open);
  // Looking up, or slightly down, is fine.
  for (double pitch : {-20.0, 10.0}) {
    p.pitch_deg = pitch;
    const DetectionResult ok = run(io::render_synthetic_face(p).bgr);
    EXPECT_EQ(ok.reason, Reason::ok) << pitch;
    EXPECT_FALSE(ok.head_down) << pitch;
  }
}

// ---- eyes (optional) -------------------------------------------------------------------------

TEST(Detector, EyeSearchFindsThePupilsAndMeasuresHNose) {
  DetectorConfig c = blob_defaults();
  c.eye_search = true;
  for (double tilt : {-30.0, 0.0, 20.0}) {
    const auto f = face(1.0, tilt);
    const DetectionResult r = run(f.bgr, c);
    ASSERT_EQ(r.reason, Reason::ok) << tilt;
    ASSERT_TRUE(r.eyes_found) << tilt;
    EXPECT_TRUE(r.h_nose_from_eyes);
    EXPECT_LT(dist(r.eye_left, f.truth.eye_left), 1.5) << tilt;
    EXPECT_LT(dist(r.eye_right, f.truth.eye_right), 1.5) << tilt;
    const double truth_h =
        std::hypot(f.truth.nostril_centre.x - (f.truth.eye_left.x + f.truth.eye_right.x) / 2,
                   f.truth.nostril_centre.y - (f.truth.eye_left.y + f.truth.eye_right.y) / 2);
    EXPECT_NEAR(r.h_nose_px, truth_h, 1.5) << tilt;
    EXPECT_LT(dist(r.mouth_centre, f.truth.mouth_centre), 2.0) << tilt;
  }
  // Without eyes drawn the estimate from the face height is used.
  io::SyntheticFaceParams p;
  p.mouth_open = 1.0;
  p.draw_eyes = false;
  const DetectionResult r = run(io::render_synthetic_face(p).bgr, c);
  EXPECT_EQ(r.reason, Reason::ok);
  EXPECT_FALSE(r.eyes_found);
  EXPECT_FALSE(r.h_nose_from_eyes);
  EXPECT_DOUBLE_EQ(r.h_nose_px, c.h_nose_over_face_height * r.face.height);
}

TEST(Detector, EyeSearchKeepsTheHeadDownRefusal) {
  DetectorConfig c = blob_defaults();
  c.eye_search = true;
  io::SyntheticFaceParams p;
  p.mouth_open = 1.0;
  p.pitch_deg = 30.0;
  const DetectionResult r = run(io::render_synthetic_face(p).bgr, c);
  EXPECT_EQ(r.reason, Reason::head_down);
  EXPECT_FALSE(r.mouth_found);
}

// ---- scale -----------------------------------------------------------------------------------

TEST(Detector, ScalingTheImageMovesTheDetectionsWithIt) {
  const auto base = face(1.0);
  const DetectionResult r0 = run(base.bgr);
  ASSERT_EQ(r0.reason, Reason::ok);
  for (double k : {0.5, 0.75, 1.25, 1.5, 2.0}) {
    const cv::Size size(static_cast<int>(640 * k), static_cast<int>(480 * k));
    const auto f = face(1.0, 0.0, 200.0 * k, size);
    const DetectionResult r = run(f.bgr);
    ASSERT_EQ(r.reason, Reason::ok) << k;
    EXPECT_EQ(r.block_px, static_cast<int>(std::lround(16 * k))) << k;
    expect_matches_truth(r, f.truth, 1.0 + 0.5 * k, "scale " + std::to_string(k));
    EXPECT_NEAR(r.nostril_centre.x, r0.nostril_centre.x * k, 1.5 * k) << k;
    EXPECT_NEAR(r.nostril_centre.y, r0.nostril_centre.y * k, 1.5 * k) << k;
    EXPECT_NEAR(r.face.width, r0.face.width * k, 0.06 * r0.face.width * k) << k;
    EXPECT_NEAR(r.mouth_centre.y, r0.mouth_centre.y * k, 2.0 * k) << k;
    EXPECT_NEAR(r.mouth_area_norm, r0.mouth_area_norm, 0.15 * r0.mouth_area_norm) << k;
  }
}

TEST(Detector, OddImageSizesWork) {
  for (cv::Size size : {cv::Size(641, 479), cv::Size(333, 257), cv::Size(1001, 777)}) {
    const double k = size.width / 640.0;
    const auto f = face(1.0, 0.0, 200.0 * k, size);
    const DetectionResult r = run(f.bgr);
    EXPECT_EQ(r.reason, Reason::ok) << size;
    expect_matches_truth(r, f.truth, 1.5 * std::max(1.0, k), "odd size");
  }
}

TEST(Detector, TinyFacesAreFoundDownToSixtyPixelsAndRefusedBelow) {
  const auto f = face(1.0, 0.0, 60.0);
  const DetectionResult r = run(f.bgr);
  EXPECT_EQ(r.reason, Reason::ok);
  expect_matches_truth(r, f.truth, 1.0, "60 px face");
  const DetectionResult tiny = run(face(1.0, 0.0, 16.0).bgr);
  EXPECT_NE(tiny.reason, Reason::ok);
  EXPECT_FALSE(tiny.mouth_open);
}

TEST(Detector, HugeFaceNeedsTheDefaultsFaceRelativeNostrilLimits) {
  const auto f = face(1.0, 0.0, 360.0);  // taller than the frame: closer than 300 mm
  const DetectionResult r = run(f.bgr);
  EXPECT_EQ(r.reason, Reason::ok);
  expect_matches_truth(r, f.truth, 1.0, "huge");
  // The thesis's fixed 200 px area limit rejects its nostrils (about 260 px each).
  EXPECT_EQ(run(f.bgr, DetectorConfig::thesis()).reason, Reason::no_nostril_pair);
}

// ---- edge cases ----------------------------------------------------------------------------

TEST(Detector, UniformImagesHaveNoSkin) {
  for (cv::Scalar c : {cv::Scalar(0, 0, 0), cv::Scalar(255, 255, 255), cv::Scalar(128, 128, 128),
                       cv::Scalar(200, 60, 20)}) {
    const cv::Mat img(480, 640, CV_8UC3, c);
    const DetectionResult r = run(img);
    EXPECT_EQ(r.reason, Reason::no_skin) << c;
    EXPECT_FALSE(r.face_found);
    EXPECT_EQ(r.skin_blocks, 0);
  }
}

TEST(Detector, UniformSkinColourFillsTheFrameWithoutNostrils) {
  const cv::Mat img(480, 640, CV_8UC3, cv::Scalar(70, 100, 150));
  const DetectionResult r = run(img);
  EXPECT_EQ(r.reason, Reason::no_nostril_pair);
  EXPECT_TRUE(r.face_found);
  EXPECT_EQ(r.candidate_count, 0);
}

TEST(Detector, NoFaceWhenTheOnlySkinIsASmallPatch) {
  cv::Mat img(480, 640, CV_8UC3, cv::Scalar(120, 90, 70));
  img(cv::Rect(320, 240, 16, 16)).setTo(cv::Scalar(70, 100, 150));  // one block of skin
  const DetectionResult r = run(img);
  EXPECT_EQ(r.reason, Reason::no_face);
  EXPECT_EQ(r.skin_blocks, 1);
  EXPECT_FALSE(r.face_found);
}

TEST(Detector, BadInputIsReportedNotCrashedOn) {
  vision::Detector d(blob_defaults());
  EXPECT_EQ(d.detect(vision::RgbView{}).reason, Reason::bad_input);
  const cv::Mat one(1, 1, CV_8UC3, cv::Scalar(70, 100, 150));
  EXPECT_EQ(d.detect(io::view_of(one)).reason, Reason::bad_input);
  const cv::Mat small(20, 40, CV_8UC3, cv::Scalar(70, 100, 150));  // 4 px blocks: 10 x 5 grid
  EXPECT_NE(d.detect(io::view_of(small)).reason, Reason::bad_input);
  const cv::Mat thin(8, 640, CV_8UC3, cv::Scalar(70, 100, 150));  // not 3 block rows
  EXPECT_EQ(d.detect(io::view_of(thin)).reason, Reason::bad_input);
  vision::RgbView bad_stride = io::view_of(one);
  bad_stride.stride = 2;
  EXPECT_EQ(d.detect(bad_stride).reason, Reason::bad_input);
}

TEST(Detector, FaceTouchingTheBorderStaysInsideTheImage) {
  for (double cx : {100.0, 540.0}) {
    io::SyntheticFaceParams p;
    p.mouth_open = 1.0;
    p.centre_x_px = cx;  // ellipse touches the left / right edge
    const auto f = io::render_synthetic_face(p);
    const DetectionResult r = run(f.bgr);
    EXPECT_EQ(r.reason, Reason::ok) << cx;
    expect_matches_truth(r, f.truth, 1.0, "border");
  }
  // Half the face out of the frame (and off the top): a valid result, whatever it says.
  for (cv::Point2d c : {cv::Point2d(0, 240), cv::Point2d(640, 240), cv::Point2d(320, 0),
                        cv::Point2d(320, 480), cv::Point2d(0, 0)}) {
    io::SyntheticFaceParams p;
    p.centre_x_px = c.x;
    p.centre_y_px = c.y;
    const DetectionResult r = run(io::render_synthetic_face(p).bgr);
    if (r.face_found) {
      EXPECT_GE(r.face.x, 0);
      EXPECT_GE(r.face.y, 0);
      EXPECT_LE(r.face.x + r.face.width, 640);
      EXPECT_LE(r.face.y + r.face.height, 480);
      EXPECT_GE(r.coarse_face.x, 0);
      EXPECT_LE(r.coarse_face.y + r.coarse_face.height, 480);
    }
    if (r.nostrils_found) {
      EXPECT_GE(r.nostril_centre.x, 0);
      EXPECT_LT(r.nostril_centre.x, 640);
    }
  }
}

TEST(Detector, TwoFacesPicksTheLargerOne) {
  cv::Mat img(480, 640, CV_8UC3, cv::Scalar(120, 90, 70));
  io::SyntheticFaceParams big, small;
  big.centre_x_px = 420;
  big.face_width_px = 200;
  big.mouth_open = 1.0;
  small.centre_x_px = 120;
  small.face_width_px = 120;
  const auto tb = io::draw_synthetic_face(img, big);
  io::draw_synthetic_face(img, small);
  const DetectionResult r = run(img);
  EXPECT_EQ(r.reason, Reason::ok);
  expect_matches_truth(r, tb, 1.0, "two faces");
}

TEST(Detector, ManyDarkSpotsOverflowTheCandidateArraySafely) {
  auto f = face(1.0);
  for (int y = 150; y < 240; y += 9)
    for (int x = 250; x < 400; x += 9)
      cv::circle(f.bgr, {x, y}, 2, cv::Scalar(10, 10, 30), cv::FILLED);
  const DetectionResult r = run(f.bgr);
  EXPECT_EQ(r.candidate_count, vision::kMaxNostrilCandidates);
  EXPECT_GT(r.candidates_dropped, 0);
}

TEST(Detector, ChannelOrderIsHonoured) {
  const auto f = face(1.0, 12.0);
  cv::Mat rgb;
  cv::cvtColor(f.bgr, rgb, cv::COLOR_BGR2RGB);
  vision::RgbView v = io::view_of(rgb);
  v.order = vision::ChannelOrder::rgb;
  vision::Detector d(blob_defaults());
  const DetectionResult a = run(f.bgr);
  const DetectionResult b = d.detect(v);
  EXPECT_EQ(a.reason, b.reason);
  EXPECT_DOUBLE_EQ(a.nostril_centre.x, b.nostril_centre.x);
  EXPECT_DOUBLE_EQ(a.mouth_centre.y, b.mouth_centre.y);
  EXPECT_EQ(a.mouth_area_px, b.mouth_area_px);
  // Reading RGB bytes as BGR swaps red and blue: the face is no longer skin, the blue-grey
  // wall is, and the face rectangle covers most of the frame.
  const DetectionResult swapped = d.detect(io::view_of(rgb));
  EXPECT_GT(swapped.face.area(), 2 * a.face.area());
}

TEST(Detector, RepeatedFramesGiveIdenticalResultsAndBothCallFormsAgree) {
  const auto f1 = face(1.0, 10.0);
  const auto f2 = face(0.0, -10.0);
  vision::Detector d(blob_defaults());
  const DetectionResult a = d.detect(io::view_of(f1.bgr));
  d.detect(io::view_of(f2.bgr));
  DetectionResult b;
  d.detect(io::view_of(f1.bgr), b);
  EXPECT_EQ(a.reason, b.reason);
  EXPECT_EQ(a.face.x, b.face.x);
  EXPECT_EQ(a.candidate_count, b.candidate_count);
  EXPECT_DOUBLE_EQ(a.pair_score, b.pair_score);
  EXPECT_DOUBLE_EQ(a.mouth_area_norm, b.mouth_area_norm);
}

TEST(Detector, SubImageViewsWithPaddedStrideWork) {
  const auto f = face(1.0);
  cv::Mat big(600, 800, CV_8UC3, cv::Scalar(0, 0, 0));
  f.bgr.copyTo(big(cv::Rect(50, 40, 640, 480)));
  const cv::Mat roi = big(cv::Rect(50, 40, 640, 480));
  const DetectionResult r = run(roi);
  EXPECT_EQ(r.reason, Reason::ok);
  expect_matches_truth(r, f.truth, 1.0, "roi");
}

TEST(Detector, DimLightStillWorksAndBrightLightBreaksTheThesisRule) {
  io::SyntheticFaceParams p;
  p.mouth_open = 1.0;
  p.brightness = 0.7;
  EXPECT_EQ(run(io::render_synthetic_face(p).bgr).reason, Reason::ok);
  p.brightness = 1.3;  // skin R = 195: above the thesis's R < 160
  const DetectionResult r = run(io::render_synthetic_face(p).bgr, DetectorConfig::thesis());
  EXPECT_TRUE(r.reason == Reason::no_skin || r.reason == Reason::no_face)
      << vision::to_string(r.reason);
  EXPECT_FALSE(r.nostrils_found);
}

TEST(Detector, ExposureNormalisationRecoversABrightFace) {
  io::SyntheticFaceParams p;
  p.mouth_open = 1.0;
  p.brightness = 1.3;
  DetectorConfig c = DetectorConfig::thesis();
  c.normalise_exposure = true;
  const auto f = io::render_synthetic_face(p);
  const DetectionResult r = run(f.bgr, c);
  EXPECT_EQ(r.reason, Reason::ok);
  expect_matches_truth(r, f.truth, 1.0, "bright, normalised");
}

// ---- config ---------------------------------------------------------------------------------

TEST(DetectorConfig, ThesisPresetHoldsTheThesisNumbers) {
  const DetectorConfig c = DetectorConfig::thesis();
  EXPECT_EQ(c.skin.r_max, 160);
  EXPECT_EQ(c.skin.g_max, 120);
  EXPECT_EQ(c.skin.b_max, 90);
  EXPECT_EQ(c.skin.rg_min, 0);
  EXPECT_EQ(c.skin.gb_min, 0);
  EXPECT_DOUBLE_EQ(c.skin.rb_factor, 1.5);
  EXPECT_DOUBLE_EQ(c.skin.r_lo, 0.38);
  EXPECT_DOUBLE_EQ(c.skin.r_hi, 0.6);
  EXPECT_DOUBLE_EQ(c.skin.g_lo, 0.27);
  EXPECT_DOUBLE_EQ(c.skin.g_hi, 0.49);
  EXPECT_DOUBLE_EQ(c.skin.b_lo, 0.02);
  EXPECT_DOUBLE_EQ(c.skin.b_hi, 0.3);
  EXPECT_EQ(c.block_px_at_640, 16);
  EXPECT_EQ(c.smooth_min_count, 1);
  EXPECT_DOUBLE_EQ(c.face_aspect_w, 3.0);
  EXPECT_DOUBLE_EQ(c.face_aspect_h, 4.0);
  EXPECT_EQ(c.nostril_area_min_at_640, 10);
  EXPECT_EQ(c.nostril_area_max_at_640, 200);
  EXPECT_DOUBLE_EQ(c.nostril_aspect_min, 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(c.nostril_aspect_max, 3.0);
  EXPECT_TRUE(c.nostril_drop_border);
  EXPECT_DOUBLE_EQ(c.pair_area_ratio_min, 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(c.pair_area_ratio_max, 3.0);
  EXPECT_DOUBLE_EQ(c.pair_slope_max, 0.5);
  EXPECT_DOUBLE_EQ(c.pair_distance_max_at_640, 50.0);
  EXPECT_DOUBLE_EQ(c.pair_slope_weight, 10.0);
  EXPECT_DOUBLE_EQ(c.nostril_area_max_face_frac, 0.0);
  EXPECT_DOUBLE_EQ(c.pair_distance_max_face_frac, 0.0);
  EXPECT_DOUBLE_EQ(c.mouth_w_over_h_nose, 2.01);
  EXPECT_DOUBLE_EQ(c.mouth_h_under_over_h_nose, 1.35);
  EXPECT_DOUBLE_EQ(c.mouth_alpha_px_at_640, 5.0);
  EXPECT_DOUBLE_EQ(c.mouth_beta_px_at_640, 5.0);
  EXPECT_FALSE(c.normalise_exposure);
  EXPECT_NO_THROW(c.validate());
  EXPECT_NO_THROW(DetectorConfig::defaults().validate());
}

TEST(DetectorConfig, PresetsByNameAndUnknownNamesThrow) {
  EXPECT_DOUBLE_EQ(DetectorConfig::preset("thesis").pair_slope_max, 0.5);
  EXPECT_DOUBLE_EQ(DetectorConfig::preset("default").pair_slope_max,
                   DetectorConfig::defaults().pair_slope_max);
  try {
    DetectorConfig::preset("fancy");
    FAIL() << "no throw";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("fancy"), std::string::npos);
  }
}

// --set NAME=VALUE's core: every listed name is settable, values land in their field with the
// field's type, and bad names or values are a ConfigError naming them.
TEST(DetectorConfig, SetConfigFieldSetsFieldsByNameAndRefusesBadText) {
  DetectorConfig c = DetectorConfig::defaults();
  vision::set_config_field(c, "align_face_margin", "-0.1");
  EXPECT_DOUBLE_EQ(c.align_face_margin, -0.1);
  vision::set_config_field(c, "align_search_keep", "8");
  EXPECT_EQ(c.align_search_keep, 8);
  vision::set_config_field(c, "align_search_gate", "true");
  EXPECT_TRUE(c.align_search_gate);
  vision::set_config_field(c, "align_search_gate", "0");
  EXPECT_FALSE(c.align_search_gate);
  vision::set_config_field(c, "align_refine_passes", "2");
  EXPECT_EQ(c.align_refine_passes, 2);
  {
    DetectorConfig bad = c;
    bad.align_refine_passes = 5;
    EXPECT_THROW(bad.validate(), ConfigError);
  }
  vision::set_config_field(c, "align_lip_start", "0.75");
  EXPECT_DOUBLE_EQ(c.align_lip_start, 0.75);
  {
    DetectorConfig bad = c;
    bad.align_lip_start = 1.5;
    EXPECT_THROW(bad.validate(), ConfigError);
  }
  vision::set_config_field(c, "skin.r_max", "170");
  EXPECT_EQ(c.skin.r_max, 170);
  vision::set_config_field(c, "skin.r_lo", "0.4");
  EXPECT_DOUBLE_EQ(c.skin.r_lo, 0.4);
  EXPECT_NO_THROW(c.validate());
  // Every name it lists is known ("1" parses as a bool, an int and a double).
  const auto names = vision::config_field_names();
  EXPECT_EQ(names.size(), 67u + 13u);  // every scalar field of DetectorConfig and SkinRule
  for (const auto name : names) {
    DetectorConfig d = DetectorConfig::defaults();
    EXPECT_NO_THROW(vision::set_config_field(d, name, "1")) << name;
  }
  const auto refused = [&](const char* name, const char* value, const char* says) {
    DetectorConfig d = DetectorConfig::defaults();
    const DetectorConfig before = d;
    try {
      vision::set_config_field(d, name, value);
      ADD_FAILURE() << name << "=" << value << " accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
    // Nothing half-set.
    EXPECT_EQ(d.align_search_keep, before.align_search_keep);
    EXPECT_EQ(d.align_face_margin, before.align_face_margin);
    EXPECT_EQ(d.align_search_gate, before.align_search_gate);
  };
  refused("no_such_field", "1", "no_such_field");
  refused("align_search_keep", "8.5", "align_search_keep");
  refused("align_search_keep", "", "whole number");
  refused("align_search_keep", "0x10", "whole number");
  refused("align_face_margin", "nan", "finite number");
  refused("align_face_margin", "1e999", "finite number");
  refused("align_face_margin", "-0.1 ", "finite number");
  refused("align_search_gate", "yes", "true / false");
  refused("align_face_margin", "+-1", "finite number");
  vision::set_config_field(c, "align_face_margin", "+0.5");
  EXPECT_DOUBLE_EQ(c.align_face_margin, 0.5);
  vision::set_config_field(c, "align_search_keep", "+3");
  EXPECT_EQ(c.align_search_keep, 3);
  refused("skin", "1", "unknown");
  refused("align_model", "x", "unknown");
}

TEST(DetectorConfig, OutOfRangeFieldsAreNamedByValidate) {
  auto expect_bad = [](DetectorConfig c, const char* field) {
    try {
      c.validate();
      ADD_FAILURE() << field << " accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
    EXPECT_THROW(vision::Detector{c}, ConfigError) << field;
  };
  DetectorConfig c = DetectorConfig::defaults();
  c.block_px_at_640 = 2;
  expect_bad(c, "block_px_at_640");
  c = DetectorConfig::defaults();
  c.skin.r_lo = 0.7;
  expect_bad(c, "skin.r_lo");
  c = DetectorConfig::defaults();
  c.pair_slope_max = std::nan("");
  expect_bad(c, "pair_slope_max");
  c = DetectorConfig::defaults();
  c.nostril_area_min_at_640 = 300;
  expect_bad(c, "nostril_area_min");
  c = DetectorConfig::defaults();
  c.smooth_min_count = 10;
  expect_bad(c, "smooth_min_count");
  c = DetectorConfig::defaults();
  c.mouth_open_area_frac = -1;
  expect_bad(c, "mouth_open_area_frac");
}

TEST(Reason, EveryReasonHasAName) {
  EXPECT_EQ(vision::to_string(Reason::ok), "ok");
  EXPECT_EQ(vision::to_string(Reason::no_skin), "no_skin");
  EXPECT_EQ(vision::to_string(Reason::no_face), "no_face");
  EXPECT_EQ(vision::to_string(Reason::no_nostril_pair), "no_nostril_pair");
  EXPECT_EQ(vision::to_string(Reason::mouth_closed), "mouth_closed");
  EXPECT_EQ(vision::to_string(Reason::head_down), "head_down");
  EXPECT_EQ(vision::to_string(Reason::bad_input), "bad_input");
}

}  // namespace
