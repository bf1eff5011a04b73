// The default preset's robustness steps (not in the thesis): known answers on drawn faces
// under exposure / colour changes, on skin-coloured non-faces, and on the new building blocks.
// These steps belong to the skin / dark-blob pipeline: the whole-detector tests run
// blob_defaults() (the default preset with learned_alignment off, vision/presets.hpp), since
// blob_defaults() now finds nostrils and mouth by the learned alignment instead.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "mealassist/io/image_file.hpp"
#include "mealassist/io/synthetic_face.hpp"
#include "mealassist/vision/detector.hpp"
#include "vision/presets.hpp"
#include "vision/steps.hpp"

namespace {

namespace io = mealassist::io;
using namespace mealassist::vision;
using namespace mealassist::vision::detail;
using mealassist::test::blob_defaults;

double dist(const PointF& a, const cv::Point2d& b) { return std::hypot(a.x - b.x, a.y - b.y); }

io::SyntheticFace drawn(double brightness = 1.0, double open = 1.0) {
  io::SyntheticFaceParams p;
  p.mouth_open = open;
  p.brightness = brightness;
  return io::render_synthetic_face(p, {640, 480});
}

DetectionResult run(const cv::Mat& bgr, const DetectorConfig& c) {
  Detector d(c);
  return d.detect(io::view_of(bgr));
}

// ---- whole detector ---------------------------------------------------------------------------

TEST(Robust, DefaultFindsABrightFaceWhoseRedTheThesisCapRejects) {
  // brightness 1.5: skin (225, 150, 105) breaks R < 160 and G < 120; the ratios still hold.
  const auto f = drawn(1.5);
  const DetectionResult th = run(f.bgr, DetectorConfig::thesis());
  EXPECT_FALSE(th.nostrils_found);
  const DetectionResult d = run(f.bgr, blob_defaults());
  ASSERT_TRUE(d.face_found) << to_string(d.reason);
  ASSERT_TRUE(d.nostrils_found) << to_string(d.reason);
  EXPECT_LT(dist(d.nostril_centre, f.truth.nostril_centre), 2.0);
}

TEST(Robust, DefaultFindsTheNostrilsUnderAWarmColourCast) {
  // A warm cast (R x 1.3, B x 0.85) over a normally lit face pushes R past 160.
  auto f = drawn(1.1);
  std::vector<cv::Mat> ch;
  cv::split(f.bgr, ch);
  ch[2].convertTo(ch[2], -1, 1.3);
  ch[0].convertTo(ch[0], -1, 0.85);
  cv::merge(ch, f.bgr);
  const DetectionResult th = run(f.bgr, DetectorConfig::thesis());
  EXPECT_FALSE(th.nostrils_found);
  const DetectionResult d = run(f.bgr, blob_defaults());
  ASSERT_TRUE(d.nostrils_found) << to_string(d.reason);
  EXPECT_LT(dist(d.nostril_centre, f.truth.nostril_centre), 2.0);
}

TEST(Robust, LocalContrastNostrilsSurviveFaintNostrils) {
  // Nostrils only 25 % darker than the skin: the thesis's t = 0.55 x skin median misses them,
  // R < 0.7 x local mean does not.
  io::SyntheticFaceParams p;
  p.mouth_open = 1.0;
  p.nostril = {110, 72, 52};
  const auto f = io::render_synthetic_face(p, {640, 480});
  EXPECT_FALSE(run(f.bgr, DetectorConfig::thesis()).nostrils_found);
  DetectorConfig c = DetectorConfig::thesis();
  c.nostril_local_ratio = 0.8;
  const DetectionResult d = run(f.bgr, c);
  ASSERT_TRUE(d.nostrils_found) << to_string(d.reason);
  EXPECT_LT(dist(d.nostril_centre, f.truth.nostril_centre), 2.0);
}

TEST(Robust, FaceThatNeedsNostrilsRefusesAFeaturelessSkinBlob) {
  cv::Mat img(480, 640, CV_8UC3, cv::Scalar(180, 170, 160));
  cv::ellipse(img, {320, 240}, {100, 130}, 0, 0, 360, cv::Scalar(70, 100, 150), cv::FILLED);
  const DetectionResult th = run(img, DetectorConfig::thesis());
  EXPECT_TRUE(th.face_found);  // the thesis: any large skin region is a face
  DetectorConfig c = blob_defaults();
  c.face_requires_nostrils = true;
  const DetectionResult d = run(img, c);
  EXPECT_FALSE(d.face_found);
  EXPECT_EQ(d.reason, Reason::no_face);
  // ... and still finds a real face.
  const auto f = drawn();
  const DetectionResult ok = run(f.bgr, c);
  EXPECT_TRUE(ok.face_found);
  EXPECT_EQ(ok.reason, Reason::ok);
}

TEST(Robust, FaceCandidatesSkipALargerSkinRegionWithoutNostrils) {
  // A face 140 px wide on the left, a larger featureless skin-coloured board on the right.
  io::SyntheticFaceParams p;
  p.mouth_open = 1.0;
  p.face_width_px = 140.0;
  p.centre_x_px = 150.0;
  auto f = io::render_synthetic_face(p, {640, 480});
  cv::rectangle(f.bgr, cv::Rect(330, 40, 290, 400), cv::Scalar(70, 100, 150), cv::FILLED);
  DetectorConfig c = blob_defaults();
  c.face_candidates = 1;  // the largest component only (defaults() tries 3)
  const DetectionResult largest = run(f.bgr, c);
  EXPECT_GT(largest.face.x, 300);  // the board
  EXPECT_FALSE(largest.nostrils_found);
  c.face_candidates = 3;
  const DetectionResult d = run(f.bgr, c);
  ASSERT_TRUE(d.nostrils_found) << to_string(d.reason);
  EXPECT_LT(dist(d.nostril_centre, f.truth.nostril_centre), 2.0);
  EXPECT_LT(d.face.x, 300);
}

TEST(Robust, CentreWeightRanksACentredComponentFirst) {
  // Two featureless skin blobs: a big one in a corner, a smaller one in the middle.
  cv::Mat img(480, 640, CV_8UC3, cv::Scalar(180, 170, 160));
  cv::rectangle(img, cv::Rect(0, 0, 200, 260), cv::Scalar(70, 100, 150), cv::FILLED);
  cv::rectangle(img, cv::Rect(270, 170, 120, 160), cv::Scalar(70, 100, 150), cv::FILLED);
  DetectorConfig c = blob_defaults();
  c.face_candidates = 2;
  EXPECT_LT(run(img, c).face.x, 100);  // size alone: the corner
  c.face_centre_weight = 4.0;
  const DetectionResult d = run(img, c);
  EXPECT_GT(d.face.x, 200);
  EXPECT_LT(d.face.x, 330);
}

TEST(Robust, BrightnessFloorRelativeToTheFrameDropsDarkBrownBlocks) {
  // Dark brown (60, 40, 28) passes the rule's ratios; with a floor of 0.3 x the frame's 95th
  // percentile of R + G + B (white: 765) it is no longer skin, the lit skin still is.
  cv::Mat img(480, 640, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::rectangle(img, cv::Rect(0, 0, 320, 480), cv::Scalar(28, 40, 60), cv::FILLED);
  cv::rectangle(img, cv::Rect(400, 100, 160, 200), cv::Scalar(70, 100, 150), cv::FILLED);
  DetectorConfig c = blob_defaults();
  EXPECT_LT(run(img, c).face.x, 100);
  c.skin_sum_min_frac = 0.3;
  const DetectionResult d = run(img, c);
  EXPECT_GT(d.face.x, 380);
}

TEST(Robust, OpenByAspectFollowsTheMouthGap) {
  DetectorConfig c = blob_defaults();
  c.mouth_open_aspect = 0.3;
  const DetectionResult open = run(drawn(1.0, 1.0).bgr, c);
  EXPECT_EQ(open.reason, Reason::ok);
  EXPECT_TRUE(open.mouth_open);
  const DetectionResult closed = run(drawn(1.0, 0.0).bgr, c);
  EXPECT_TRUE(closed.nostrils_found);
  EXPECT_FALSE(closed.mouth_open);
  EXPECT_EQ(closed.reason, Reason::mouth_closed);
}

TEST(Robust, ThesisPresetHasEveryRobustnessStepOff) {
  const DetectorConfig t = DetectorConfig::thesis();
  EXPECT_EQ(t.face_candidates, 1);
  EXPECT_FALSE(t.face_requires_nostrils);
  EXPECT_EQ(t.face_centre_weight, 0.0);
  EXPECT_EQ(t.nostril_t_quantile, 0.0);
  EXPECT_EQ(t.nostril_local_ratio, 0.0);
  EXPECT_EQ(t.mouth_t_quantile, 0.0);
  EXPECT_EQ(t.mouth_open_aspect, 0.0);
  EXPECT_EQ(t.pair_position_weight, 0.0);
  EXPECT_EQ(t.skin_sum_min_frac, 0.0);
  EXPECT_EQ(t.skin.sum_min, 0);
  EXPECT_EQ(t.skin.r_max, 160);
}

TEST(Robust, NewFieldsOutOfRangeAreRejectedByName) {
  auto bad = [](auto edit, const char* name) {
    DetectorConfig c = blob_defaults();
    edit(c);
    try {
      c.validate();
      ADD_FAILURE() << name << " accepted";
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  bad([](DetectorConfig& c) { c.face_candidates = 0; }, "face_candidates");
  bad([](DetectorConfig& c) { c.face_candidates = kMaxFaceCandidates + 1; }, "face_candidates");
  bad([](DetectorConfig& c) { c.nostril_local_ratio = 1.0; }, "nostril_local_ratio");
  bad([](DetectorConfig& c) { c.nostril_band_top = 0.96; }, "nostril_band_top");
  bad([](DetectorConfig& c) { c.mouth_t_quantile = -0.1; }, "mouth_t_quantile");
  bad([](DetectorConfig& c) { c.skin.sum_min = 800; }, "skin.sum_min");
  bad([](DetectorConfig& c) { c.skin_sum_min_frac = std::nan(""); }, "skin_sum_min_frac");
  bad([](DetectorConfig& c) { c.face_centre_weight = -1.0; }, "face_centre_weight");
  bad([](DetectorConfig& c) { c.pair_position_weight = -1.0; }, "pair_position_weight");
  bad([](DetectorConfig& c) { c.pair_expected_y_frac = 1.5; }, "pair_expected_y_frac");
}

// ---- building blocks ------------------------------------------------------------------------

TEST(RobustSteps, LargestComponentsAreSortedBySizeWithTiesInScanOrder) {
  // 5 x 4 grid: sizes 3 (top left), 1 (top right), 3 (bottom), 2 (right column).
  const std::array<std::uint8_t, 20> g = {1, 1, 1, 0, 1,  //
                                          0, 0, 0, 0, 0,  //
                                          0, 0, 0, 0, 1,  //
                                          1, 1, 1, 0, 1};
  std::vector<std::int32_t> labels(20), stack(20);
  std::array<Blob, 3> out{};
  const int n = largest_components(g, 5, 4, labels, stack, out);
  ASSERT_EQ(n, 3);
  EXPECT_EQ(out[0].area, 3);
  EXPECT_EQ(out[0].y0, 0);  // first met of the two threes
  EXPECT_EQ(out[1].area, 3);
  EXPECT_EQ(out[1].y0, 3);
  EXPECT_EQ(out[2].area, 2);
  const Blob one = largest_component(g, 5, 4, labels, stack);
  EXPECT_EQ(one.area, 3);
  EXPECT_EQ(one.y0, 0);
  std::array<Blob, 8> many{};
  EXPECT_EQ(largest_components(g, 5, 4, labels, stack, many), 4);
  EXPECT_EQ(many[3].area, 1);
}

TEST(RobustSteps, PositionWeightPrefersThePairNearTheExpectedNostrils) {
  // A decoy pair closer together (d = 12) than the true nostrils (d = 20), far from the
  // expected point: the thesis's score takes the decoy, the weighted score the nostrils.
  std::array<NostrilCandidate, 4> c{};
  const PointF at[4] = {{320, 300}, {340, 300}, {250, 200}, {262, 200}};
  for (int i = 0; i < 4; ++i) {
    c[static_cast<std::size_t>(i)].centroid = at[i];
    c[static_cast<std::size_t>(i)].area_px = 30;
  }
  const RectI face{230, 130, 200, 267};
  PairChoice plain, weighted;
  ASSERT_TRUE(choose_nostril_pair(c, {}, face, PairRules{}, plain));
  EXPECT_EQ(plain.first, 2);
  EXPECT_DOUBLE_EQ(plain.score, 12.0);
  PairRules near_expected;
  near_expected.position_weight = 20.0;
  near_expected.expected = {330, 300};
  ASSERT_TRUE(choose_nostril_pair(c, {}, face, near_expected, weighted));
  EXPECT_EQ(weighted.first, 0);
  EXPECT_EQ(weighted.second, 1);
  EXPECT_DOUBLE_EQ(weighted.score, 20.0);  // at the expected point: factor 1
}

TEST(RobustSteps, QuantileOfRedCountsSamples) {
  cv::Mat img(10, 10, CV_8UC3, cv::Scalar(0, 0, 200));
  img(cv::Rect(0, 0, 10, 1)).setTo(cv::Scalar(0, 0, 20));  // 10 % of the pixels: R = 20
  const RgbView v = io::view_of(img);
  EXPECT_EQ(quantile_r(v, {0, 0, 10, 10}, 0.05, 1), 20);
  EXPECT_EQ(quantile_r(v, {0, 0, 10, 10}, 0.10, 1), 20);
  EXPECT_EQ(quantile_r(v, {0, 0, 10, 10}, 0.11, 1), 200);
  const RotatedRectF r{{4.5, 4.5}, 10.0, 10.0, 0.0};  // samples on the pixel centres
  EXPECT_EQ(quantile_r_rotated(v, r, 10, 10, 0.10), 20);
  EXPECT_EQ(quantile_r_rotated(v, r, 10, 10, 0.5), 200);
}

TEST(RobustSteps, LocalDarkMaskMarksASpotDarkerThanItsSurroundingsAtAnyExposure) {
  for (double gain : {0.5, 1.0, 1.6}) {
    // A left-to-right ramp (shading) with a 3 x 3 spot 40 % darker than the ramp there.
    cv::Mat img(40, 60, CV_8UC3);
    for (int x = 0; x < 60; ++x) {
      const double v = std::min(255.0, (80.0 + 2.0 * x) * gain);
      img.col(x).setTo(cv::Scalar(v * 0.5, v * 0.7, v));
    }
    const double spot = std::min(255.0, (80.0 + 2.0 * 30) * gain) * 0.6;
    img(cv::Rect(29, 19, 3, 3)).setTo(cv::Scalar(spot * 0.5, spot * 0.7, spot));
    std::vector<std::uint32_t> integral(61 * 42);
    std::vector<std::uint8_t> mask(60 * 40);
    local_dark_mask(io::view_of(img), {0, 0, 60, 40}, 4, 0.8, integral, mask);
    int n = 0;
    for (int y = 0; y < 40; ++y)
      for (int x = 0; x < 60; ++x) {
        const bool in_spot = x >= 29 && x <= 31 && y >= 19 && y <= 21;
        EXPECT_EQ(mask[static_cast<std::size_t>(y * 60 + x)], in_spot ? 1 : 0)
            << "gain " << gain << " x " << x << " y " << y;
        n += mask[static_cast<std::size_t>(y * 60 + x)];
      }
    EXPECT_EQ(n, 9);
  }
}

TEST(RobustSteps, LocalDarkMaskEqualsTheDefinitionOnRandomImages) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 6; ++trial) {
    const int w = 5 + 13 * trial, h = 4 + 7 * trial, radius = 1 + trial;
    cv::Mat img(h + 4, w + 6, CV_8UC3);
    cv::randu(img, cv::Scalar(0, 0, 0), cv::Scalar(256, 256, 256));
    const RectI rect{3, 2, w, h};
    std::vector<std::uint32_t> integral(static_cast<std::size_t>((w + 1) * (h + 2)));
    std::vector<std::uint8_t> mask(static_cast<std::size_t>(w * h));
    const double ratio = 0.7;
    local_dark_mask(io::view_of(img), rect, radius, ratio, integral, mask);
    const long k = std::lround(ratio * 256.0);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        long sum = 0, n = 0;
        for (int yy = std::max(0, y - radius); yy <= std::min(h - 1, y + radius); ++yy)
          for (int xx = std::max(0, x - radius); xx <= std::min(w - 1, x + radius); ++xx, ++n)
            sum += img.at<cv::Vec3b>(rect.y + yy, rect.x + xx)[2];
        const long v = img.at<cv::Vec3b>(rect.y + y, rect.x + x)[2];
        ASSERT_EQ(mask[static_cast<std::size_t>(y * w + x)], v * n * 256 < k * sum ? 1 : 0)
            << "trial " << trial << " x " << x << " y " << y;
      }
  }
}

TEST(RobustSteps, MosaicSumQuantileReadsTheSamplePoints) {
  cv::Mat img(64, 64, CV_8UC3, cv::Scalar(10, 20, 30));          // R + G + B = 60
  img(cv::Rect(0, 0, 64, 16)).setTo(cv::Scalar(100, 100, 100));  // top quarter: 300
  const RgbView v = io::view_of(img);
  EXPECT_EQ(mosaic_sum_quantile(v, 16, 0.5), 60);
  EXPECT_EQ(mosaic_sum_quantile(v, 16, 0.95), 300);
}

}  // namespace
