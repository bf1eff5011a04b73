// The tree cascade of the learned alignment (vision::ert_fit, the ErtLevel part of the model
// format): hand-made trees whose answer is known, pixels outside the image, the format's
// round trip and its refusals.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "mealassist/common/error.hpp"
#include "mealassist/vision/align.hpp"

namespace {

using namespace mealassist;
using vision::AlignModel;
using vision::ErtLevel;
using vision::PointF;
using vision::Shape68;

// A 100 x 100 grey image (value 50) with one bright pixel at (60, 40).
struct Img {
  std::vector<std::uint8_t> px = std::vector<std::uint8_t>(100 * 100 * 3, 50);
  Img() { set(60, 40, 200); }
  void set(int x, int y, std::uint8_t v) {
    for (int c = 0; c < 3; ++c) px[static_cast<std::size_t>((y * 100 + x) * 3 + c)] = v;
  }
  vision::RgbView view() const { return {px.data(), 100, 100, 300, vision::ChannelOrder::rgb}; }
};

// One level, one tree of depth 1: feature 0 at unit point (u0, v0) (anchor 0), feature 1 at
// (0.2, 0.2); the left leaf (grey(0) - grey(1) > thresh) moves every point +0.05 in x, the
// right leaf -0.05 in y.
AlignModel one_split(double u0, double v0, float thresh) {
  AlignModel m = AlignModel::builtin();  // the linear parts do not matter to ert_fit
  m.scan_gate.clear();  // nor the scan gates (the trees then end the file, but for a 0 count)
  m.scan_gate_threshold.clear();
  m.opening = {};  // nor the opening regressor
  m.lips.clear();  // nor the lip trees (their level count, 0, then the opening trees', end it)
  m.opening_trees = {};
  for (std::size_t k = 0; k < 68; ++k)
    m.ert_mean[k] = {0.3 + 0.4 * static_cast<double>(k % 8) / 7.0,
                     0.3 + 0.4 * static_cast<double>(k / 8) / 8.0};
  ErtLevel lv;
  lv.depth = 1;
  lv.anchor = {0, 0};
  lv.delta = {{u0 - m.ert_mean[0].x, v0 - m.ert_mean[0].y},
              {0.2 - m.ert_mean[0].x, 0.2 - m.ert_mean[0].y}};
  lv.splits = {{0, 1, thresh}};
  std::vector<float> leaves(2 * 136, 0.0f);
  for (std::size_t k = 0; k < 68; ++k) {
    leaves[2 * k] = 0.05f;             // left leaf: x
    leaves[136 + 2 * k + 1] = -0.05f;  // right leaf: y
  }
  lv.set_leaves(leaves);
  m.ert = {lv};
  m.check();
  return m;
}

TEST(ErtFit, AHandMadeSplitGoesLeftOnABrightPixelAndRightWithoutIt) {
  Img img;
  const AlignModel m = one_split(0.6, 0.4, 100.0f);
  vision::AlignScratch s;
  s.reserve(m);
  Shape68 out;
  // Rectangle (0, 0) - (100, 100): unit point (0.6, 0.4) is pixel (60, 40), grey 200 - 50 > 100.
  ASSERT_TRUE(vision::ert_fit(img.view(), m, 0, 0, 100, 100, s, out));
  for (std::size_t k = 0; k < 68; ++k) {
    EXPECT_NEAR(out[k].x, (m.ert_mean[k].x + 0.05) * 100 + 0.5, 1e-3) << k;
    EXPECT_NEAR(out[k].y, m.ert_mean[k].y * 100 + 0.5, 1e-3) << k;
  }
  img.set(60, 40, 50);
  ASSERT_TRUE(vision::ert_fit(img.view(), m, 0, 0, 100, 100, s, out));
  EXPECT_NEAR(out[5].x, m.ert_mean[5].x * 100 + 0.5, 1e-3);
  EXPECT_NEAR(out[5].y, (m.ert_mean[5].y - 0.05) * 100 + 0.5, 1e-3);
  // The same rectangle moved by (7, -3) moves the answer with it (the pixel moves too).
  Img moved;
  moved.set(60, 40, 50);
  moved.set(67, 37, 200);
  ASSERT_TRUE(vision::ert_fit(moved.view(), m, 7, -3, 107, 97, s, out));
  EXPECT_NEAR(out[5].x, (m.ert_mean[5].x + 0.05) * 100 + 7.5, 1e-3);
}

TEST(ErtFit, PixelsOutsideTheImageReadZeroNotTheBorder) {
  Img img;
  // Feature 0 at unit (-0.3, 0.5): outside. 0 - 50 = -50 is not > -25 (right leaf); a
  // repeated border (50 - 50 = 0) would go left.
  const AlignModel m = one_split(-0.3, 0.5, -25.0f);
  vision::AlignScratch s;
  s.reserve(m);
  Shape68 out;
  ASSERT_TRUE(vision::ert_fit(img.view(), m, 0, 0, 100, 100, s, out));
  EXPECT_NEAR(out[9].x, m.ert_mean[9].x * 100 + 0.5, 1e-3);
  EXPECT_NEAR(out[9].y, (m.ert_mean[9].y - 0.05) * 100 + 0.5, 1e-3);
}

TEST(ErtFit, FeaturePixelsRoundToTheNearestPixelIndex) {
  Img img;  // bright pixel index (60, 40): its centre is at 60, 40 in the trees' coordinates
  vision::AlignScratch s;
  Shape68 out;
  for (const auto& [u, left] : {std::pair{0.596, true}, std::pair{0.604, true},
                                std::pair{0.594, false}, std::pair{0.606, false}}) {
    const AlignModel m = one_split(u, 0.4, 100.0f);
    s.reserve(m);
    ASSERT_TRUE(vision::ert_fit(img.view(), m, 0, 0, 100, 100, s, out));
    const double moved_x = out[3].x - (m.ert_mean[3].x * 100 + 0.5);
    EXPECT_NEAR(moved_x, left ? 5.0 : 0.0, 1e-3) << "u " << u;
  }
}

// Level 1 turns the shape by +90 deg (image axes, y down) about its centre; level 2's
// feature offset (0.1, 0) must turn with it to (0, 0.1): the similarity transform goes from
// the mean shape to the current one.
TEST(ErtFit, FeatureOffsetsTurnAndScaleWithTheCurrentShape) {
  AlignModel m = one_split(0.6, 0.4, 100.0f);
  double mx = 0, my = 0;
  for (const PointF& p : m.ert_mean) mx += p.x / 68, my += p.y / 68;
  ErtLevel turn;
  turn.depth = 1;
  turn.anchor = {0, 1};
  turn.delta = {{0, 0}, {0, 0}};
  turn.splits = {{0, 1, -1000.0f}};  // always left
  std::vector<float> leaves(2 * 136, 0.0f);
  for (std::size_t k = 0; k < 68; ++k) {
    const double x = m.ert_mean[k].x - mx, y = m.ert_mean[k].y - my;
    leaves[2 * k] = static_cast<float>(-y - x);  // (x, y) -> (-y, x)
    leaves[2 * k + 1] = static_cast<float>(x - y);
  }
  turn.set_leaves(leaves);
  ErtLevel probe = m.ert[0];
  probe.anchor = {0, 0};
  probe.delta = {{0.1, 0.0}, {0.0, -0.25}};
  m.ert = {turn, probe};
  m.check();
  // Where point 0 lands after the turn, and the probe 0.1 below it (in image pixels).
  const double x0 = mx - (m.ert_mean[0].y - my), y0 = my + (m.ert_mean[0].x - mx);
  Img img;
  img.set(60, 40, 50);
  img.set(static_cast<int>(std::lround(x0 * 100)), static_cast<int>(std::lround((y0 + 0.1) * 100)),
          200);
  vision::AlignScratch s;
  s.reserve(m);
  Shape68 out;
  ASSERT_TRUE(vision::ert_fit(img.view(), m, 0, 0, 100, 100, s, out));
  EXPECT_NEAR(out[0].x, (x0 + 0.05) * 100 + 0.5, 0.01);  // left leaf of level 2
  EXPECT_NEAR(out[0].y, y0 * 100 + 0.5, 0.01);
}

TEST(ErtFit, DegenerateRectanglesAndAModelWithoutTreesReturnFalse) {
  Img img;
  const AlignModel m = one_split(0.6, 0.4, 100.0f);
  vision::AlignScratch s;
  s.reserve(m);
  Shape68 out;
  const double nan = std::nan("");
  EXPECT_FALSE(vision::ert_fit(img.view(), m, 0, 0, 2, 2, s, out));
  EXPECT_FALSE(vision::ert_fit(img.view(), m, 10, 10, 5, 50, s, out));
  EXPECT_FALSE(vision::ert_fit(img.view(), m, nan, 0, 100, 100, s, out));
  EXPECT_FALSE(vision::ert_fit(img.view(), m, 0, 0, 1e9, 1e9, s, out));
  AlignModel none = m;
  none.ert.clear();
  EXPECT_FALSE(vision::ert_fit(img.view(), none, 0, 0, 100, 100, s, out));
  vision::AlignScratch small;  // not reserved for this model: refused, not overrun
  EXPECT_FALSE(vision::ert_fit(img.view(), m, 0, 0, 100, 100, small, out));
}

// The lip trees' first shape: their mean placed in the lip window (from_points 0), the shape's
// own lips (1), or a blend. One level of one tree that moves nothing shows the first shape.
TEST(LipFit, TheFirstShapeIsTheMeanTheShapesOwnLipsOrABlend) {
  Img img;
  AlignModel m = one_split(0.6, 0.4, 100.0f);
  for (std::size_t k = 0; k < vision::kLipPoints; ++k)
    m.lip_mean[k] = {0.3 + 0.02 * static_cast<double>(k), 0.5 + 0.01 * static_cast<double>(k % 4)};
  ErtLevel still;
  still.depth = 1;
  still.anchor = {0, 1};
  still.delta = {{0, 0}, {0, 0}};
  still.splits = {{0, 1, -1000.0f}};
  still.set_leaves(std::vector<float>(2 * 40, 0.0f));
  m.lips = {still};
  m.check();
  vision::AlignScratch s;
  s.reserve(m);
  Shape68 shape{};
  for (std::size_t k = 0; k < 68; ++k)  // a face's points; its mouth 48..67 around (50, 60)
    shape[k] = {30.0 + 0.6 * static_cast<double>(k % 17), 20.0 + 0.5 * static_cast<double>(k / 4)};
  shape[48] = {40.0, 60.0};
  shape[54] = {60.0, 60.0};
  const vision::Window w = vision::lip_window(m, shape);
  ASSERT_GT(w.side, 4.0);
  const double x0 = w.cx - 0.5 - w.side / 2, y0 = w.cy - 0.5 - w.side / 2;
  Shape68 mean_start = shape, own = shape, half = shape;
  ASSERT_TRUE(vision::lip_fit(img.view(), m, s, mean_start, 0.0));
  ASSERT_TRUE(vision::lip_fit(img.view(), m, s, own, 1.0));
  ASSERT_TRUE(vision::lip_fit(img.view(), m, s, half, 0.5));
  for (std::size_t k = 0; k < vision::kLipPoints; ++k) {
    const PointF placed{x0 + m.lip_mean[k].x * w.side + 0.5, y0 + m.lip_mean[k].y * w.side + 0.5};
    const PointF& p = mean_start[vision::kLipFirst + k];
    EXPECT_NEAR(p.x, placed.x, 1e-3) << k;
    EXPECT_NEAR(p.y, placed.y, 1e-3) << k;
    EXPECT_NEAR(own[vision::kLipFirst + k].x, shape[vision::kLipFirst + k].x, 1e-3) << k;
    EXPECT_NEAR(own[vision::kLipFirst + k].y, shape[vision::kLipFirst + k].y, 1e-3) << k;
    EXPECT_NEAR(half[vision::kLipFirst + k].x, (placed.x + shape[vision::kLipFirst + k].x) / 2,
                1e-3);
  }
  for (std::size_t k = 0; k < vision::kLipFirst; ++k) EXPECT_EQ(own[k].x, shape[k].x);  // lips only
}

TEST(ErtFormat, RoundTripKeepsSplitsAndLeavesExactly) {
  AlignModel m = one_split(0.6, 0.4, 100.0f);
  {
    std::vector<float> v(m.ert[0].leaves.size());
    for (std::size_t k = 0; k < v.size(); ++k) v[k] = m.ert[0].leaf(k);
    v[17] = 0.0123f;
    m.ert[0].set_leaves(v);
    EXPECT_NEAR(m.ert[0].leaf(17), 0.0123f, 0.05 / 32767.0);  // int16 steps of the largest / 32767
  }
  const AlignModel back = AlignModel::parse(m.serialize());
  ASSERT_EQ(back.ert.size(), 1u);
  const ErtLevel& a = m.ert[0];
  const ErtLevel& b = back.ert[0];
  EXPECT_EQ(b.depth, 1);
  EXPECT_EQ(b.trees(), 1u);
  EXPECT_EQ(b.anchor, a.anchor);
  EXPECT_EQ(b.splits[0].a, 0);
  EXPECT_EQ(b.splits[0].b, 1);
  EXPECT_EQ(b.splits[0].thresh, 100.0f);
  ASSERT_EQ(b.leaves.size(), a.leaves.size());
  EXPECT_EQ(b.leaves, a.leaves);
  EXPECT_EQ(b.leaf_scale, a.leaf_scale);
  for (std::size_t k = 0; k < 68; ++k) EXPECT_NEAR(back.ert_mean[k].x, m.ert_mean[k].x, 1e-7);
  EXPECT_EQ(AlignModel::parse(back.serialize()).serialize(), back.serialize());
}

/// one_split with its two leaves as coefficients on a basis of two directions: the left leaf
/// (1, 0) (every point +0.05 in x), the right (0, 1) (every point -0.05 in y).
AlignModel one_split_with_basis(double u0, double v0, float thresh) {
  AlignModel m = one_split(u0, v0, thresh);
  ErtLevel& lv = m.ert[0];
  lv.components = 2;
  lv.basis.assign(2 * 136, 0.0f);
  for (std::size_t k = 0; k < 68; ++k) {
    lv.basis[2 * k] = 0.05f;
    lv.basis[136 + 2 * k + 1] = -0.05f;
  }
  lv.set_leaves(std::vector<float>{1.0f, 0.0f, 0.0f, 1.0f});
  m.check();
  return m;
}

TEST(ErtFit, LeavesOnABasisMoveThePointsAsTheOffsetsTheyStandFor) {
  Img img;
  for (const float thresh : {100.0f, 200.0f}) {  // left (the bright pixel) and right
    const AlignModel full = one_split(0.6, 0.4, thresh);
    const AlignModel based = one_split_with_basis(0.6, 0.4, thresh);
    vision::AlignScratch s;
    s.reserve(full);
    Shape68 a, b;
    ASSERT_TRUE(vision::ert_fit(img.view(), full, 0, 0, 99, 99, s, a));
    ASSERT_TRUE(vision::ert_fit(img.view(), based, 0, 0, 99, 99, s, b));
    for (std::size_t k = 0; k < 68; ++k) {
      EXPECT_NEAR(b[k].x, a[k].x, 1e-4) << thresh << " " << k;
      EXPECT_NEAR(b[k].y, a[k].y, 1e-4) << thresh << " " << k;
    }
  }
}

/// The message of the ConfigError parse() throws on `bytes` ("" when it parses).
std::string parse_error(const std::vector<std::byte>& bytes) {
  try {
    (void)AlignModel::parse(bytes);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}
std::string parse_error(const AlignModel& m) { return parse_error(m.serialize()); }

TEST(ErtFormat, ParseRefusesBadIndicesDepthsAndTruncatedTrees) {
  const AlignModel good = one_split(0.6, 0.4, 100.0f);
  AlignModel m = good;
  m.ert[0].splits[0].b = 2;  // only 2 feature pixels
  EXPECT_NE(parse_error(m).find("split pixel index"), std::string::npos) << parse_error(m);
  m = good;
  m.ert[0].anchor[1] = 68;
  EXPECT_NE(parse_error(m).find("feature anchor 68"), std::string::npos) << parse_error(m);
  // The tree count and depth fields, written by hand (one tree of depth 1: 12 bytes of split,
  // a 4-byte scale, a basis size of 0 and 2 x 136 int16 leaves follow them, then the scan
  // gate count, the opening regressor count, the lip level count and the opening tree count,
  // all 0).
  {
    const auto ok = good.serialize();
    const std::size_t depth_at = ok.size() - 4 - 4 - 4 - 4 - 2 * 136 * 2 - 4 - 4 - 12 - 4;
    std::int32_t v;
    std::memcpy(&v, ok.data() + depth_at, 4);
    ASSERT_EQ(v, 1);
    std::memcpy(&v, ok.data() + depth_at - 4, 4);
    ASSERT_EQ(v, 1);
    for (const auto& [at, value, what] :
         {std::tuple{depth_at, 9, "depth 9"}, std::tuple{depth_at, 0, "depth 0"},
          std::tuple{depth_at - 4, 0, "tree count 0"},
          std::tuple{depth_at - 4, 10001, "tree count 10001"}}) {
      auto b = ok;
      const std::int32_t w = value;
      std::memcpy(b.data() + at, &w, 4);
      const std::string e = parse_error(b);
      EXPECT_NE(e.find(what), std::string::npos) << what << ": " << e;
    }
    // A header asking for 10000 trees of depth 8 in a short file: refused before allocating.
    auto b = ok;
    const std::int32_t trees = 10000, depth = 8;
    std::memcpy(b.data() + depth_at - 4, &trees, 4);
    std::memcpy(b.data() + depth_at, &depth, 4);
    EXPECT_NE(parse_error(b).find("truncated at the tree splits"), std::string::npos)
        << parse_error(b);
  }
  m = good;
  m.ert[0].delta[0].x = std::nan("");
  EXPECT_NE(parse_error(m).find("finite"), std::string::npos) << parse_error(m);
  // Cut inside the trees.
  auto bytes = good.serialize();
  bytes.resize(bytes.size() - 100);
  try {
    (void)AlignModel::parse(bytes);
    FAIL() << "parsed a truncated tree level";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
  // check() refuses what a program could build wrong.
  m = good;
  m.ert[0].leaves.edit().pop_back();
  EXPECT_THROW(m.check(), ConfigError);
  m = good;
  m.ert[0].leaf_scale = 0.0f;
  EXPECT_THROW(m.check(), ConfigError);
  EXPECT_NE(parse_error(m).find("leaf scale"), std::string::npos) << parse_error(m);
  m = good;
  for (PointF& p : m.ert_mean) p = {0.5, 0.5};  // no spread: no similarity transform
  EXPECT_THROW(m.check(), ConfigError);
  EXPECT_NE(parse_error(m).find("degenerate tree mean shape"), std::string::npos) << parse_error(m);
  m = good;
  m.ert[0].splits[0].a = 5;
  EXPECT_THROW(m.check(), ConfigError);
}

TEST(ErtFormat, ALeafBasisRoundTripsAndBadOnesAreRefusedByName) {
  const AlignModel good = one_split_with_basis(0.6, 0.4, 100.0f);
  const AlignModel back = AlignModel::parse(good.serialize());
  ASSERT_EQ(back.ert.size(), 1u);
  EXPECT_EQ(back.ert[0].components, 2);
  EXPECT_EQ(back.ert[0].basis, good.ert[0].basis);
  EXPECT_EQ(back.ert[0].leaves, good.ert[0].leaves);
  EXPECT_EQ(back.serialize(), good.serialize());
  // The basis size field (after the leaf scale; 2 x 136 floats of basis and 2 x 2 int16
  // coefficients follow it, then the four trailing counts).
  const auto ok = good.serialize();
  const std::size_t size_at = ok.size() - 4 * 4 - 2 * 2 * 2 - 4 * 2 * 136 - 4;
  std::int32_t v;
  std::memcpy(&v, ok.data() + size_at, 4);
  ASSERT_EQ(v, 2);
  for (const auto& [value, what] :
       {std::pair{136, "leaf basis size 136 is not 0..135"}, std::pair{-1, "leaf basis size -1"},
        std::pair{100, "truncated"}}) {
    auto b = ok;
    const std::int32_t w = value;
    std::memcpy(b.data() + size_at, &w, 4);
    const std::string e = parse_error(b);
    EXPECT_NE(e.find(what), std::string::npos) << what << ": " << e;
  }
  AlignModel m = good;
  m.ert[0].basis[5] = std::nanf("");
  EXPECT_THROW(m.check(), ConfigError);
  EXPECT_NE(parse_error(m).find("finite"), std::string::npos) << parse_error(m);
  m = good;
  m.ert[0].basis.pop_back();  // not 2 rows of 136
  EXPECT_THROW(m.check(), ConfigError);
  m = good;
  m.ert[0].leaves = std::vector<std::int16_t>(2 * 136, 0);  // offsets, not coefficients
  EXPECT_THROW(m.check(), ConfigError);
  m = good;
  m.ert[0].components = 0;  // coefficients read as offsets
  EXPECT_THROW(m.check(), ConfigError);
}

}  // namespace
