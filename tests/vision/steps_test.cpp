// Each step of the detector on small images built in the test, with known answers.
#include "vision/steps.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "mealassist/io/image_file.hpp"

namespace {

using namespace mealassist::vision;
using namespace mealassist::vision::detail;

cv::Mat solid(int w, int h, int r, int g, int b) {
  return cv::Mat(h, w, CV_8UC3, cv::Scalar(b, g, r));
}
RgbView view(const cv::Mat& m) { return mealassist::io::view_of(m); }

const CompiledSkin kThesisSkin{DetectorConfig::thesis().skin};

// ---- skin rule (3.8) ----------------------------------------------------------------------

struct SkinCase {
  int r, g, b;
  bool skin;
  const char* why;
};

TEST(SkinRule, ThesisBoundariesAreStrictInequalities) {
  // Each pair: the first colour passes, the second fails exactly one condition at its limit.
  const SkinCase cases[] = {
      {159, 100, 70, true, "R just below 160"},
      {160, 100, 70, false, "R = 160"},
      {155, 119, 80, true, "G just below 120"},
      {155, 120, 80, false, "G = 120"},
      {159, 110, 89, true, "B just below 90"},
      {159, 110, 90, false, "B = 90"},
      {101, 100, 50, true, "R - G = 1"},
      {100, 100, 50, false, "R - G = 0"},
      {121, 90, 80, true, "R - 1.5B = 1"},
      {120, 90, 80, false, "R - 1.5B = 0"},
      {96, 61, 60, true, "G - B = 1"},
      {96, 60, 60, false, "G - B = 0"},
      {119, 60, 20, true, "r = 0.598"},
      {120, 60, 20, false, "r = 0.6"},
      {77, 74, 50, true, "r = 0.383"},
      {76, 74, 50, false, "r = 0.38"},
      {50, 28, 23, true, "g = 0.277"},
      {50, 27, 23, false, "g = 0.27"},
      {55, 43, 3, true, "b = 0.0297"},
      {55, 43, 2, false, "b = 0.02"},
      {0, 0, 0, false, "black"},
      {255, 255, 255, false, "white"},
  };
  for (const auto& c : cases) EXPECT_EQ(kThesisSkin.test(c.r, c.g, c.b), c.skin) << c.why;
}

TEST(SkinRule, SumOfSixteenSamplesEqualsRuleOnTheirMean) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> d(0, 255);
  for (int i = 0; i < 20000; ++i) {
    const int r = d(rng), g = d(rng), b = d(rng);
    ASSERT_EQ(kThesisSkin.test_sum(16 * r, 16 * g, 16 * b, 16), kThesisSkin.test(r, g, b))
        << r << " " << g << " " << b;
  }
}

TEST(SkinRule, MatchesTheRuleWrittenInFloatingPointOnRandomColours) {
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> d(0, 255);
  for (int i = 0; i < 50000; ++i) {
    const int R = d(rng), G = d(rng), B = d(rng);
    const double s = R + G + B;
    bool ref = R < 160 && G < 120 && B < 90 && R - G > 0 && R - 1.5 * B > 0 && G - B > 0;
    if (s > 0) {
      const long r1e4 = 10000L * R, g1e4 = 10000L * G, b1e4 = 10000L * B, S = R + G + B;
      ref = ref && r1e4 > 3800 * S && r1e4 < 6000 * S && g1e4 > 2700 * S && g1e4 < 4900 * S &&
            b1e4 > 200 * S && b1e4 < 3000 * S;
    } else {
      ref = false;
    }
    ASSERT_EQ(kThesisSkin.test(R, G, B), ref) << R << " " << G << " " << B;
  }
}

TEST(SkinRule, GainScaledRuleEqualsTheRuleOnTheDarkenedPixels) {
  std::mt19937 rng(13);
  std::uniform_int_distribution<int> d(0, 255);
  std::uniform_real_distribution<double> gd(0.3, 1.0);
  for (int i = 0; i < 20000; ++i) {
    const double gain = gd(rng);
    const CompiledSkin scaled = kThesisSkin.scaled_for_gain(gain);
    const int R = d(rng), G = d(rng), B = d(rng);
    // The rule on (R, G, B) * gain in real numbers: limits on the darkened values, ratios and
    // differences unchanged in sign.
    const bool limits = R * gain < 160 && G * gain < 120 && B * gain < 90;
    SkinRule no_limits = DetectorConfig::thesis().skin;
    no_limits.r_max = no_limits.g_max = no_limits.b_max = 256;
    const bool want = limits && CompiledSkin(no_limits).test(R, G, B);
    ASSERT_EQ(scaled.test(R, G, B), want) << R << " " << G << " " << B << " gain " << gain;
  }
  EXPECT_EQ(kThesisSkin.scaled_for_gain(1.0).r_max, 160);
  EXPECT_EQ(kThesisSkin.scaled_for_gain(0.5).r_max, 256);  // 320 capped: every byte passes
  EXPECT_EQ(kThesisSkin.scaled_for_gain(0.8).r_max, 200);
  EXPECT_TRUE(kThesisSkin.scaled_for_gain(0.8).fits16);
}

// ---- mosaic (3.9) --------------------------------------------------------------------------

TEST(Mosaic, BlockSideScalesWithImageWidth) {
  EXPECT_EQ(block_size_for(640, 16), 16);
  EXPECT_EQ(block_size_for(320, 16), 8);
  EXPECT_EQ(block_size_for(1280, 16), 32);
  EXPECT_EQ(block_size_for(960, 16), 24);
  EXPECT_EQ(block_size_for(100, 16), 4);  // never below 4: the 4 x 4 sample grid needs it
  EXPECT_EQ(block_size_for(1, 16), 4);
}

TEST(Mosaic, BlockColourIsTheMeanOfTheSixteenRepresentativePointsOnly) {
  cv::Mat img = solid(32, 32, 10, 10, 10);
  // Block (1, 1) covers 16..31; its points are (16 + 4i, 16 + 4j). Paint them only.
  int k = 0;
  long want_r = 0;
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i, ++k) {
      img.at<cv::Vec3b>(16 + 4 * j, 16 + 4 * i) = cv::Vec3b(1, 2, static_cast<uchar>(100 + k));
      want_r += 100 + k;
    }
  const BlockSums s = block_sums(view(img), 1, 1, 16);
  EXPECT_EQ(s.r, want_r);
  EXPECT_EQ(s.g, 32);
  EXPECT_EQ(s.b, 16);
  const BlockSums s0 = block_sums(view(img), 0, 0, 16);  // untouched block
  EXPECT_EQ(s0.r, 160);
}

TEST(Mosaic, MarksExactlyTheSkinBlocks) {
  cv::Mat img = solid(64, 48, 70, 90, 120);                       // blue-grey wall: not skin
  img(cv::Rect(16, 16, 16, 16)).setTo(cv::Scalar(70, 100, 150));  // skin block (1, 1)
  img(cv::Rect(48, 32, 16, 16)).setTo(cv::Scalar(70, 100, 150));  // skin block (3, 2)
  std::vector<std::uint8_t> g(12);
  EXPECT_EQ(mosaic_skin(view(img), kThesisSkin, 16, 4, 3, g), 2);
  const std::vector<std::uint8_t> want{0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1};
  EXPECT_EQ(g, want);
}

// ---- smoothing (3.10) and the largest component -------------------------------------------

TEST(Smoothing, ThresholdOneGrowsABlockIntoItsThreeByThreeNeighbourhood) {
  std::vector<std::uint8_t> g(25, 0), out(25);
  g[12] = 1;  // centre of 5 x 5
  smooth3x3(g, 5, 5, 1, out);
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 5; ++x)
      EXPECT_EQ(out[static_cast<std::size_t>(y * 5 + x)],
                (std::abs(x - 2) <= 1 && std::abs(y - 2) <= 1) ? 1 : 0);
}

TEST(Smoothing, HigherThresholdRemovesIsolatedBlocksAndKeepsDenseOnes) {
  std::vector<std::uint8_t> g(36, 0), out(36);
  g[0] = 1;  // isolated corner
  for (int y = 2; y < 5; ++y)
    for (int x = 2; x < 5; ++x) g[static_cast<std::size_t>(y * 6 + x)] = 1;
  smooth3x3(g, 6, 6, 4, out);
  EXPECT_EQ(out[0], 0);
  EXPECT_EQ(out[3 * 6 + 3], 1);  // centre: 9
  EXPECT_EQ(out[2 * 6 + 2], 1);  // corner of the square: 4
  EXPECT_EQ(out[1 * 6 + 1], 0);  // diagonal outside: 1
}

TEST(Smoothing, SumsAtTheGridBorderCountOnlyCellsInside) {
  std::vector<std::uint8_t> g(9, 1), out(9);
  smooth3x3(g, 3, 3, 9, out);  // only the centre sees nine cells
  EXPECT_EQ(out, (std::vector<std::uint8_t>{0, 0, 0, 0, 1, 0, 0, 0, 0}));
  smooth3x3(g, 3, 3, 4, out);  // corners see four
  EXPECT_EQ(out, std::vector<std::uint8_t>(9, 1));
}

TEST(LargestComponent, PicksTheBiggestAndJoinsDiagonalNeighbours) {
  // 6 x 4: a diagonal chain of 4 (8-connected) and a 2 x 1 bar.
  const std::vector<std::uint8_t> m{1, 0, 0, 0, 1, 1,  //
                                    0, 1, 0, 0, 0, 0,  //
                                    0, 0, 1, 0, 0, 0,  //
                                    0, 0, 0, 1, 0, 0};
  std::vector<std::int32_t> labels(24), stack(24);
  const Blob b = largest_component(m, 6, 4, labels, stack);
  EXPECT_EQ(b.area, 4);
  EXPECT_DOUBLE_EQ(b.sum_x / b.area, 1.5);
  EXPECT_DOUBLE_EQ(b.sum_y / b.area, 1.5);
  EXPECT_EQ(b.x0, 0);
  EXPECT_EQ(b.y1, 3);
}

TEST(LargestComponent, EmptyMaskGivesZeroArea) {
  const std::vector<std::uint8_t> m(12, 0);
  std::vector<std::int32_t> labels(12), stack(12);
  EXPECT_EQ(largest_component(m, 4, 3, labels, stack).area, 0);
}

// ---- face rectangle (Fig. 3.14) and second pass --------------------------------------------

TEST(FaceRectangle, IsThreeKByFourKCentredOnTheCentroid) {
  // S = 1200 -> k = 10 -> 30 x 40 centred on (100, 100).
  const RectI r = face_rectangle(100, 100, 1200, 3, 4, 640, 480);
  EXPECT_EQ(r.width, 30);
  EXPECT_EQ(r.height, 40);
  EXPECT_EQ(r.x, 85);
  EXPECT_EQ(r.y, 80);
}

TEST(FaceRectangle, IsClippedToTheImage) {
  const RectI r = face_rectangle(5, 470, 1200, 3, 4, 640, 480);
  EXPECT_EQ(r.x, 0);
  EXPECT_EQ(r.y, 450);
  EXPECT_EQ(r.x + r.width, 20);
  EXPECT_EQ(r.y + r.height, 480);
  EXPECT_TRUE(face_rectangle(-100, -100, 100, 3, 4, 640, 480).empty());
  EXPECT_TRUE(face_rectangle(100, 100, 0, 3, 4, 640, 480).empty());
}

TEST(SkinPass, CountsEverySkinPixelAndItsCentroid) {
  cv::Mat img = solid(100, 80, 70, 90, 120);
  img(cv::Rect(20, 10, 30, 20)).setTo(cv::Scalar(70, 100, 150));
  std::vector<std::uint8_t> mask(100 * 80);
  const Blob b = skin_pass(view(img), kThesisSkin, RectI{10, 5, 60, 40}, mask);
  EXPECT_EQ(b.area, 600);
  EXPECT_DOUBLE_EQ(b.sum_x / b.area, 34.5);
  EXPECT_DOUBLE_EQ(b.sum_y / b.area, 19.5);
  EXPECT_EQ(mask[static_cast<std::size_t>((10 - 5) * 60 + (20 - 10))], 1);
  EXPECT_EQ(mask[static_cast<std::size_t>((9 - 5) * 60 + (20 - 10))], 0);
}

TEST(SkinPass, RgbAndBgrViewsOfTheSameColoursAgree) {
  cv::Mat bgr(40, 50, CV_8UC3);
  cv::randu(bgr, cv::Scalar(40, 60, 90), cv::Scalar(100, 130, 170));
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  RgbView v2 = view(rgb);
  v2.order = ChannelOrder::rgb;
  std::vector<std::uint8_t> m1(2000), m2(2000);
  const Blob a = skin_pass(view(bgr), kThesisSkin, RectI{0, 0, 50, 40}, m1);
  const Blob b = skin_pass(v2, kThesisSkin, RectI{0, 0, 50, 40}, m2);
  EXPECT_GT(a.area, 0);
  EXPECT_EQ(a.area, b.area);
  EXPECT_EQ(m1, m2);
}

TEST(SkinPass, MaskEqualsThePixelRuleOnRandomImagesForEveryKernel) {
  // Every SIMD level the CPU has (portable, AVX2, AVX-512BW), the thesis rule (16-bit kernels)
  // and a rule with a threshold too fine for 16 bits (32-bit kernel), both channel orders;
  // odd widths exercise the scalar tails.
  SkinRule fine = DetectorConfig::thesis().skin;
  fine.r_lo = 0.3801;
  fine.rb_factor = 1.4999;
  // The default rule (no absolute caps) and one with a brightness floor take the same paths.
  SkinRule floor = DetectorConfig::defaults().skin;
  floor.sum_min = 200;
  for (const SkinRule& rule :
       {DetectorConfig::thesis().skin, fine, DetectorConfig::defaults().skin, floor}) {
    const CompiledSkin skin(rule);
    std::mt19937 rng(5);
    for (int trial = 0; trial < 6; ++trial) {
      const int w = 17 + trial * 23, h = 9 + trial;
      cv::Mat img(h, w, CV_8UC3);
      cv::randu(img, cv::Scalar(0, 0, 0), cv::Scalar(256, 256, 256));
      // Half the rows near skin colours so both answers occur often.
      cv::Mat lower = img(cv::Rect(0, 0, w, h / 2));
      cv::randu(lower, cv::Scalar(30, 60, 90), cv::Scalar(110, 130, 170));
      for (int level = 2; level >= 0; --level)
        for (ChannelOrder order : {ChannelOrder::bgr, ChannelOrder::rgb}) {
          const int used = limit_simd(level);
          EXPECT_LE(used, level);
          RgbView v = view(img);
          v.order = order;
          std::vector<std::uint8_t> mask(static_cast<std::size_t>(w * h));
          const Blob b = skin_pass(v, skin, RectI{0, 0, w, h}, mask);
          const Channels c = channels_of(order);
          int n = 0;
          double sx = 0;
          for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
              const std::uint8_t* p = img.ptr<std::uint8_t>(y) + 3 * x;
              const bool k = skin.test(p[c.r], p[c.g], p[c.b]);
              ASSERT_EQ(mask[static_cast<std::size_t>(y * w + x)], k ? 1 : 0)
                  << "x " << x << " y " << y << " fits16 " << skin.fits16;
              n += k;
              sx += k ? x : 0;
            }
          EXPECT_EQ(b.area, n);
          EXPECT_DOUBLE_EQ(b.sum_x, sx);
          EXPECT_GT(n, 0);
        }
      limit_simd(2);
    }
  }
  EXPECT_TRUE(CompiledSkin(DetectorConfig::thesis().skin).fits16);
  EXPECT_FALSE(CompiledSkin(fine).fits16);
  EXPECT_TRUE(CompiledSkin(floor).fits16);
}

TEST(SkinMedian, IsTheMedianRedOfTheSkinPixels) {
  cv::Mat img = solid(40, 40, 70, 90, 120);
  img(cv::Rect(0, 0, 40, 20)).setTo(cv::Scalar(70, 100, 150));  // R 150
  img(cv::Rect(0, 20, 40, 12)).setTo(cv::Scalar(60, 90, 130));  // R 130 (skin too)
  std::vector<std::uint8_t> mask(1600);
  skin_pass(view(img), kThesisSkin, RectI{0, 0, 40, 40}, mask);
  EXPECT_EQ(skin_median_r(view(img), RectI{0, 0, 40, 40}, mask, 1), 150);
}

// ---- row profile (3.11, 3.12) ---------------------------------------------------------------

TEST(RowProfile, IsTheSkinFractionPerRowAveragedOverTwoNPlusOneRows) {
  cv::Mat img = solid(10, 6, 70, 90, 120);
  // Row y has y + 1 skin pixels of 10 (rows 0..5).
  for (int y = 0; y < 6; ++y) img(cv::Rect(0, y, y + 1, 1)).setTo(cv::Scalar(70, 100, 150));
  const RectI face{0, 0, 10, 6};
  std::vector<std::uint8_t> mask(60);
  skin_pass(view(img), kThesisSkin, face, mask);
  std::vector<float> raw(6), w(6);
  row_profile(view(img), kThesisSkin, face, face, mask, 1, raw, w);
  for (int y = 0; y < 6; ++y)
    EXPECT_FLOAT_EQ(raw[static_cast<std::size_t>(y)], static_cast<float>(y + 1) / 10.0f);
  EXPECT_FLOAT_EQ(w[0], (0.1f + 0.2f) / 2);  // rows 0, 1 exist
  EXPECT_FLOAT_EQ(w[2], (0.2f + 0.3f + 0.4f) / 3);
  EXPECT_FLOAT_EQ(w[5], (0.5f + 0.6f) / 2);
}

TEST(RowProfile, PixelsOutsideTheMaskRectangleAreTestedDirectly) {
  cv::Mat img = solid(20, 4, 70, 90, 120);
  img(cv::Rect(0, 0, 20, 4)).setTo(cv::Scalar(70, 100, 150));
  std::vector<std::uint8_t> mask(20 * 4);
  const RectI mrect{5, 1, 5, 2};
  skin_pass(view(img), kThesisSkin, mrect, mask);
  std::vector<float> raw(4), w(4);
  row_profile(view(img), kThesisSkin, RectI{0, 0, 20, 4}, mrect, mask, 0, raw, w);
  for (float v : raw) EXPECT_FLOAT_EQ(v, 1.0f);
}

// ---- labelling -----------------------------------------------------------------------------

TEST(RunLabeler, AgreesWithOpenCvOnRandomMasks) {
  std::mt19937 rng(3);
  RunLabeler lab;
  for (int trial = 0; trial < 40; ++trial) {
    const int w = 5 + static_cast<int>(rng() % 60), h = 5 + static_cast<int>(rng() % 50);
    const double p = 0.1 + 0.5 * (trial % 5) / 4.0;
    cv::Mat m(h, w, CV_8U);
    std::bernoulli_distribution on(p);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) m.at<uchar>(y, x) = on(rng) ? 1 : 0;
    lab.label(std::span<const std::uint8_t>(m.data, static_cast<std::size_t>(w * h)), w, h);
    cv::Mat labels, stats, cents;
    const int n = cv::connectedComponentsWithStats(m, labels, stats, cents, 8, CV_32S);
    ASSERT_EQ(static_cast<int>(lab.blobs().size()), n - 1) << "trial " << trial;
    std::vector<std::tuple<int, int, int, int, int>> a, b;  // area, x0, y0, x1, y1
    for (const Blob& bl : lab.blobs()) a.emplace_back(bl.area, bl.x0, bl.y0, bl.x1, bl.y1);
    for (int i = 1; i < n; ++i) {
      const int x0 = stats.at<int>(i, cv::CC_STAT_LEFT), y0 = stats.at<int>(i, cv::CC_STAT_TOP);
      b.emplace_back(stats.at<int>(i, cv::CC_STAT_AREA), x0, y0,
                     x0 + stats.at<int>(i, cv::CC_STAT_WIDTH) - 1,
                     y0 + stats.at<int>(i, cv::CC_STAT_HEIGHT) - 1);
    }
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    ASSERT_EQ(a, b) << "trial " << trial;
  }
}

TEST(RunLabeler, ComputesCentroidAndBorderContact) {
  const int w = 8, h = 6;
  std::vector<std::uint8_t> m(w * h, 0);
  for (int y = 2; y < 4; ++y)
    for (int x = 2; x < 5; ++x) m[static_cast<std::size_t>(y * w + x)] = 1;
  m[0] = 1;
  RunLabeler lab;
  lab.label(m, w, h);
  ASSERT_EQ(lab.blobs().size(), 2u);
  const Blob& corner = lab.blobs()[0].area == 1 ? lab.blobs()[0] : lab.blobs()[1];
  const Blob& box = lab.blobs()[0].area == 1 ? lab.blobs()[1] : lab.blobs()[0];
  EXPECT_TRUE(corner.touches_border);
  EXPECT_FALSE(box.touches_border);
  EXPECT_EQ(box.area, 6);
  EXPECT_DOUBLE_EQ(box.sum_x / box.area, 3.0);
  EXPECT_DOUBLE_EQ(box.sum_y / box.area, 2.5);
}

// ---- nostril filters and pair (3.6.1, 3.6.2, 3.15) ----------------------------------------

Blob blob_at(int x0, int y0, int w, int h, bool border = false) {
  Blob b;
  b.area = w * h;
  b.x0 = x0;
  b.y0 = y0;
  b.x1 = x0 + w - 1;
  b.y1 = y0 + h - 1;
  b.sum_x = (x0 + (w - 1) / 2.0) * b.area;
  b.sum_y = (y0 + (h - 1) / 2.0) * b.area;
  b.touches_border = border;
  return b;
}

TEST(NostrilFilter, DropsBorderTooSmallTooLargeAndElongatedComponents) {
  const std::vector<Blob> blobs{
      blob_at(10, 10, 5, 5),       // keep: 25 px, AR 1
      blob_at(0, 10, 5, 5, true),  // touches the face rectangle
      blob_at(30, 10, 3, 3),       // 9 px < 10
      blob_at(40, 10, 15, 15),     // 225 px > 200
      blob_at(60, 10, 12, 4),      // AR 3: not < 3
      blob_at(80, 10, 11, 4),      // AR 2.75: keep
      blob_at(90, 10, 2, 6),       // AR 1/3: not > 1/3
  };
  std::array<NostrilCandidate, 8> out{};
  int dropped = -1;
  const int n = filter_nostril_candidates(blobs, RectI{100, 200, 300, 300}, true, 10, 200, 1.0 / 3,
                                          3.0, out, &dropped);
  ASSERT_EQ(n, 2);
  EXPECT_EQ(dropped, 0);
  EXPECT_DOUBLE_EQ(out[0].centroid.x, 112.0);  // image coordinates
  EXPECT_DOUBLE_EQ(out[0].centroid.y, 212.0);
  EXPECT_EQ(out[1].area_px, 44);
  // Border components are kept when the filter is off.
  EXPECT_EQ(filter_nostril_candidates(blobs, RectI{0, 0, 300, 300}, false, 10, 200, 1.0 / 3, 3.0,
                                      out, &dropped),
            3);
}

TEST(NostrilFilter, CountsCandidatesBeyondTheCapacity) {
  std::vector<Blob> blobs;
  for (int i = 0; i < 10; ++i) blobs.push_back(blob_at(10 * i, 5, 4, 4));
  std::array<NostrilCandidate, 4> out{};
  int dropped = 0;
  EXPECT_EQ(filter_nostril_candidates(blobs, RectI{0, 0, 200, 50}, true, 10, 200, 1.0 / 3, 3.0, out,
                                      &dropped),
            4);
  EXPECT_EQ(dropped, 6);
}

NostrilCandidate cand(double x, double y, int area) {
  NostrilCandidate c;
  c.centroid = {x, y};
  c.area_px = area;
  c.aspect = 1.0;
  return c;
}

TEST(NostrilPair, PicksTheMinimumScoreAndOrdersLeftRight) {
  const std::vector<NostrilCandidate> c{cand(140, 100, 50), cand(100, 100, 50), cand(120, 100, 50)};
  const std::vector<float> profile(200, 0.0f);
  PairChoice pc;
  ASSERT_TRUE(choose_nostril_pair(c, profile, RectI{0, 0, 200, 200}, PairRules{}, pc));
  // Pairs at distance 20 (0-2, 1-2) tie below 40 (0-1); the first found (0, 2) wins.
  EXPECT_DOUBLE_EQ(pc.distance, 20.0);
  EXPECT_DOUBLE_EQ(pc.score, 20.0);
  EXPECT_EQ(pc.first, 2);  // x = 120 is left of x = 140
  EXPECT_EQ(pc.second, 0);
}

TEST(NostrilPair, RejectsSteepFarAndUnequalPairs) {
  const std::vector<float> profile(300, 0.0f);
  PairChoice pc;
  const RectI face{0, 0, 300, 300};
  const PairRules rules;  // the thesis's: area ratio in (1/3, 3), |slope| < 0.5, d < 50
  // slope 0.5 exactly is rejected (|slope| < 0.5), 0.49 passes.
  EXPECT_FALSE(choose_nostril_pair(std::vector{cand(100, 100, 50), cand(120, 110, 50)}, profile,
                                   face, rules, pc));
  EXPECT_TRUE(choose_nostril_pair(std::vector{cand(100, 100, 50), cand(120, 109.8, 50)}, profile,
                                  face, rules, pc));
  // d = 50 is rejected, 49 passes.
  EXPECT_FALSE(choose_nostril_pair(std::vector{cand(100, 100, 50), cand(150, 100, 50)}, profile,
                                   face, rules, pc));
  EXPECT_TRUE(choose_nostril_pair(std::vector{cand(100, 100, 50), cand(149, 100, 50)}, profile,
                                  face, rules, pc));
  // area ratio 3 is rejected, 2.9 passes.
  EXPECT_FALSE(choose_nostril_pair(std::vector{cand(100, 100, 30), cand(120, 100, 90)}, profile,
                                   face, rules, pc));
  EXPECT_TRUE(choose_nostril_pair(std::vector{cand(100, 100, 31), cand(120, 100, 90)}, profile,
                                  face, rules, pc));
  // a vertical pair has no finite slope
  EXPECT_FALSE(choose_nostril_pair(std::vector{cand(100, 100, 50), cand(100, 120, 50)}, profile,
                                   face, rules, pc));
}

TEST(NostrilPair, ScoreFollowsEquationThreeFifteen) {
  // Pair A at rows with skin share 0.9 (nostril rows: bright cheeks), pair B at 0.2 (eyes).
  std::vector<float> profile(300, 0.2f);
  for (int y = 195; y <= 205; ++y) profile[static_cast<std::size_t>(y)] = 0.9f;
  const std::vector<NostrilCandidate> c{cand(100, 100, 50), cand(130, 100, 50),   // B, d = 30
                                        cand(100, 200, 50), cand(140, 204, 50)};  // A, d ~ 40.2
  PairChoice pc;
  ASSERT_TRUE(choose_nostril_pair(c, profile, RectI{0, 0, 300, 300}, PairRules{}, pc));
  EXPECT_EQ(pc.first, 2);
  EXPECT_EQ(pc.second, 3);
  const double d = std::hypot(40.0, 4.0);
  EXPECT_NEAR(pc.score, (10 * 0.1 + d) * 0.1 * 0.1, 1e-6);
  EXPECT_NEAR(pc.slope, 0.1, 1e-12);
}

// ---- mouth rectangle (3.16 - 3.22) --------------------------------------------------------

TEST(MouthRect, LevelNostrilsGiveTheThesisRectangle) {
  // h_nose = 50: W = 100.5, h_under = 67.5; alpha = beta = 5.
  const RotatedRectF r = mouth_search_rect({90, 100}, {110, 100}, 50, 2.01, 1.35, 5, 5);
  EXPECT_NEAR(r.width_px, 100.5 - 10, 1e-9);  // C1..C2: W - 2 beta
  EXPECT_NEAR(r.height_px, 67.5 - 5, 1e-9);   // C1..C3: h_under - alpha
  EXPECT_NEAR(r.centre.x, 100, 1e-9);
  EXPECT_NEAR(r.centre.y, 100 + (5 + 67.5) / 2, 1e-9);
  EXPECT_NEAR(r.angle_rad, 0, 1e-12);
}

TEST(MouthRect, TurnsWithTheNostrilAxisAlongThePerpendicularBisector) {
  const double a = 30.0 * M_PI / 180.0;
  const PointF c{200, 200};
  const PointF L{c.x - 15 * std::cos(a), c.y - 15 * std::sin(a)};
  const PointF R{c.x + 15 * std::cos(a), c.y + 15 * std::sin(a)};
  const RotatedRectF r = mouth_search_rect(L, R, 40, 2.01, 1.35, 5, 5);
  EXPECT_NEAR(r.angle_rad, a, 1e-12);
  const double mid = (5 + 1.35 * 40) / 2;
  // Centre lies on the bisector, mid below the nostril centre (perpendicular, downwards).
  EXPECT_NEAR(r.centre.x, c.x - mid * std::sin(a), 1e-9);
  EXPECT_NEAR(r.centre.y, c.y + mid * std::cos(a), 1e-9);
  const double along = (r.centre.x - c.x) * std::cos(a) + (r.centre.y - c.y) * std::sin(a);
  EXPECT_NEAR(along, 0.0, 1e-9);
}

TEST(MouthRect, SamplingAndMappingBackFindADarkSpot) {
  cv::Mat img = solid(200, 200, 150, 100, 70);
  cv::circle(img, {110, 95}, 4, cv::Scalar(10, 10, 10), cv::FILLED);
  const RotatedRectF r{{100, 100}, 60, 40, 25.0 * M_PI / 180.0};
  std::vector<std::uint8_t> m(60 * 40);
  sample_dark_rotated(view(img), r, 60, 60, 40, m);
  RunLabeler lab;
  lab.label(m, 60, 40);
  ASSERT_EQ(lab.blobs().size(), 1u);
  const Blob& b = lab.blobs()[0];
  const PointF p = rotated_to_image(r, 60, 40, b.sum_x / b.area + 0.5, b.sum_y / b.area + 0.5);
  EXPECT_NEAR(p.x, 110, 0.75);
  EXPECT_NEAR(p.y, 95, 0.75);
  EXPECT_NEAR(b.area, M_PI * 16, 15);
}

TEST(MouthRect, SamplesOutsideTheImageAreNotDark) {
  cv::Mat img = solid(50, 50, 10, 10, 10);  // all dark
  // Covers x, y in [-9.7, 10.3]: pixel centres 0..10 inside the image, 11 x 11 samples.
  const RotatedRectF r{{0.3, 0.3}, 20, 20, 0.0};
  std::vector<std::uint8_t> m(400);
  sample_dark_rotated(view(img), r, 60, 20, 20, m);
  int n = 0;
  for (auto v : m) n += v;
  EXPECT_EQ(n, 121);
}

}  // namespace
