// The learned face alignment (vision/align.hpp): the model format and its validation, the
// window descriptor, the linear maps, the derived points, and the default detector preset
// (which runs it) on drawn faces and on frames without a face.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "mealassist/common/error.hpp"
#include "mealassist/io/image_file.hpp"
#include "mealassist/io/synthetic_face.hpp"
#include "mealassist/vision/align.hpp"
#include "mealassist/vision/detector.hpp"
#include "vision/presets.hpp"

namespace {

using namespace mealassist;
using vision::AlignModel;
using vision::AlignScratch;
using vision::HogSpec;
using vision::LinearMap;
using vision::PointF;
using vision::Shape68;
using vision::Window;

// ---- model format ------------------------------------------------------------------------

/// The message of the ConfigError that parse() throws on `bytes` ("" when it parses).
std::string parse_error(const std::vector<std::byte>& bytes) {
  try {
    (void)AlignModel::parse(bytes);
  } catch (const ConfigError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("wrong exception type: ") + e.what();
  }
  return "";
}

std::int32_t read_i32(const std::vector<std::byte>& b, std::size_t at) {
  std::int32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

void write_i32(std::vector<std::byte>& b, std::size_t at, std::int32_t v) {
  std::memcpy(b.data() + at, &v, 4);
}

bool contains(const std::string& s, const std::string& what) {
  return s.find(what) != std::string::npos;
}

/// Bit-for-bit the same 68 points.
bool same_shape(const Shape68& a, const Shape68& b) {
  for (std::size_t k = 0; k < a.size(); ++k)
    if (a[k].x != b[k].x || a[k].y != b[k].y) return false;
  return true;
}

TEST(AlignModel, BuiltinModelParsesAndHasStagesAndScores) {
  const AlignModel& m = AlignModel::builtin();
  EXPECT_GE(m.stages.size(), 1u);
  EXPECT_EQ(m.face.cols, 1);
  EXPECT_EQ(m.open.cols, 1);
  EXPECT_EQ(m.face.rows, vision::face_input_length(m) + 1);
  EXPECT_EQ(m.face_parts, 1);   // the shipped model: window + eyes, nose, mouth
  EXPECT_GE(m.ert.size(), 1u);  // and regression trees after the linear stages
  EXPECT_EQ(m.open.rows, vision::open_input_length(m) + 1);
  ASSERT_EQ(m.scan_gate.size(), 2u);  // the scan's gates on stage 1's and stage 2's input
  for (std::size_t k = 0; k < m.scan_gate.size(); ++k) {
    EXPECT_EQ(m.scan_gate[k].rows, vision::stage_input_length(m, k) + 1);
    EXPECT_EQ(m.scan_gate[k].cols, 1);
    EXPECT_TRUE(std::isfinite(m.scan_gate_threshold[k]));
  }
  for (const LinearMap& s : m.stages) {
    EXPECT_EQ(s.cols, 2 * vision::kShapePoints);
    EXPECT_EQ(s.w.size(), static_cast<std::size_t>(s.rows) * static_cast<std::size_t>(s.cols));
  }
  EXPECT_TRUE(std::isfinite(m.face_threshold));
  EXPECT_TRUE(std::isfinite(m.open_threshold));
  EXPECT_GT(m.window_scale, 0.0);
  EXPECT_GT(m.init_side, 0.0);
  // Its mean shape is a face: eyes above nostrils above the mouth, left of right.
  const vision::ShapePoints d = vision::derive(m.mean_shape);
  EXPECT_LT(d.eye_left.x, d.eye_right.x);
  EXPECT_LT(d.nostril_left.x, d.nostril_right.x);
  EXPECT_LT(d.eye_left.y, d.nostril_mid.y);
  EXPECT_LT(d.nostril_mid.y, d.mouth.y);
}

TEST(AlignModel, TheBuiltInModelReadsItsLargeArraysInPlaceAndCopiesThemOnlyToEditThem) {
  const AlignModel& b = AlignModel::builtin();
  // The tree leaves and the linear maps' weights point into the program's read-only bytes.
  ASSERT_FALSE(b.ert.empty());
  for (const vision::ErtLevel& lv : b.ert) EXPECT_TRUE(lv.leaves.borrowed());
  for (const vision::ErtLevel& lv : b.lips) EXPECT_TRUE(lv.leaves.borrowed());
  for (const LinearMap& st : b.stages) EXPECT_TRUE(st.w.borrowed());
  EXPECT_TRUE(b.face.w.borrowed());
  // The same numbers as a parse that copies them.
  const std::vector<std::byte> bytes = b.serialize();
  const AlignModel copied = AlignModel::parse(bytes);
  EXPECT_FALSE(copied.ert[0].leaves.borrowed());
  EXPECT_FALSE(copied.stages[0].w.borrowed());
  EXPECT_TRUE(copied.ert[0].leaves == b.ert[0].leaves);
  EXPECT_TRUE(copied.stages[0].w == b.stages[0].w);
  EXPECT_EQ(copied.serialize(), bytes);
  // An edit of a copy is made on its own values: the built-in model is unchanged.
  AlignModel edited = b;
  const float before = b.stages[0].w[7];
  const std::int16_t leaf_before = b.ert[0].leaves[3];
  edited.stages[0].w.edit()[7] = before + 1.0f;
  edited.ert[0].leaves.edit()[3] = static_cast<std::int16_t>(leaf_before + 1);
  EXPECT_FALSE(edited.stages[0].w.borrowed());
  EXPECT_EQ(edited.stages[0].w[7], before + 1.0f);
  EXPECT_EQ(edited.ert[0].leaves[3], leaf_before + 1);
  EXPECT_EQ(b.stages[0].w[7], before);
  EXPECT_EQ(b.ert[0].leaves[3], leaf_before);
  EXPECT_TRUE(edited.stages[1].w.borrowed());  // the rest still in place
}

TEST(AlignModel, SerializeParseRoundTripIsBitIdentical) {
  const std::vector<std::byte> bytes = AlignModel::builtin().serialize();
  const AlignModel again = AlignModel::parse(bytes);
  EXPECT_EQ(again.serialize(), bytes);
  EXPECT_EQ(again.stages.size(), AlignModel::builtin().stages.size());
  EXPECT_EQ(again.face_threshold, AlignModel::builtin().face_threshold);
  // An edited model keeps its edits through the round trip.
  AlignModel edited = again;
  edited.face_threshold = 0.125;
  edited.stages[0].w.edit()[3] = 1.5f;
  const AlignModel back = AlignModel::parse(edited.serialize());
  EXPECT_EQ(back.face_threshold, 0.125);
  EXPECT_EQ(back.stages[0].w[3], 1.5f);
  EXPECT_EQ(back.serialize(), edited.serialize());
}

TEST(AlignModel, ParseRejectsABadMagicByName) {
  auto b = AlignModel::builtin().serialize();
  b[0] = std::byte{'X'};
  EXPECT_TRUE(contains(parse_error(b), "bad magic")) << parse_error(b);
  EXPECT_TRUE(contains(parse_error({}), "truncated")) << parse_error({});
}

TEST(AlignModel, ParseRejectsAnotherVersionNamingIt) {
  auto b = AlignModel::builtin().serialize();
  const std::int32_t v = read_i32(b, 4);
  for (std::int32_t other : {v + 1, 2, -7}) {  // 3 (v - 1) is read too: next test
    write_i32(b, 4, other);
    const std::string e = parse_error(b);
    EXPECT_TRUE(contains(e, "version " + std::to_string(other))) << e;
  }
}

/// Where `m`'s open_shape field sits in its version-4 bytes: after mouth_scale, before the
/// open score's rows and columns.
std::size_t open_shape_offset(const AlignModel& m, const std::vector<std::byte>& b) {
  const float ms = static_cast<float>(m.mouth_scale);
  for (std::size_t p = 8; p + 12 <= b.size(); p += 4) {
    float f;
    std::memcpy(&f, b.data() + p - 4, 4);
    if (f == ms && read_i32(b, p) == m.open_shape && read_i32(b, p + 4) == m.open.rows &&
        read_i32(b, p + 8) == m.open.cols)
      return p;
  }
  return 0;
}

/// A level's leaves as the offsets they stand for, without a basis (the same sums).
void expand_basis(vision::ErtLevel& lv, std::size_t offsets) {
  if (lv.components == 0) return;
  const std::size_t k = static_cast<std::size_t>(lv.components), n = lv.leaves.size() / k;
  std::vector<float> full(n * offsets, 0.0f);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t c = 0; c < k; ++c)
      for (std::size_t j = 0; j < offsets; ++j)
        full[i * offsets + j] += lv.leaf(i * k + c) * lv.basis[c * offsets + j];
  lv.components = 0;
  lv.basis.clear();
  lv.set_leaves(full);
}
void expand_bases(AlignModel& m) {
  for (vision::ErtLevel& lv : m.ert) expand_basis(lv, 2 * vision::kShapePoints);
  for (vision::ErtLevel& lv : m.lips) expand_basis(lv, 2 * vision::kLipPoints);
}

/// `m` without its opening trees and leaf bases, written in version 7 (version 8, the
/// trailing opening tree count taken out).
std::vector<std::byte> without_opening_trees(AlignModel& m) {
  m.opening_trees = {};
  expand_bases(m);
  std::vector<std::byte> b = m.serialize(8);
  if (b.size() < 8) {
    ADD_FAILURE() << "a serialised model of " << b.size() << " bytes";
    return b;
  }
  EXPECT_EQ(read_i32(b, b.size() - 4), 0);  // no opening trees
  b.erase(b.end() - 4, b.end());
  write_i32(b, 4, 7);
  return b;
}

/// `m` without its lip trees and opening trees, written in version 6 (the trailing lip level
/// count of version 7 taken out too).
std::vector<std::byte> without_lips(AlignModel& m) {
  m.lips.clear();
  std::vector<std::byte> b = without_opening_trees(m);
  if (b.size() < 8) return b;
  EXPECT_EQ(read_i32(b, b.size() - 4), 0);  // no lip trees
  b.erase(b.end() - 4, b.end());
  write_i32(b, 4, 6);
  return b;
}

/// `m` without its lip trees and opening regressor, written in version 5 (the trailing opening
/// count of version 6 taken out too).
std::vector<std::byte> without_opening(AlignModel& m) {
  m.opening = {};
  std::vector<std::byte> b = without_lips(m);
  if (b.size() < 8) return b;
  EXPECT_EQ(read_i32(b, b.size() - 4), 0);  // no opening regressor
  b.erase(b.end() - 4, b.end());
  write_i32(b, 4, 5);
  return b;
}

/// The built-in model without its scan gates and opening regressor, written in `version` (3
/// or 4: the trailing gate count of version 5 taken out too).
std::vector<std::byte> without_gates(AlignModel& m, std::int32_t version) {
  m.scan_gate.clear();
  m.scan_gate_threshold.clear();
  std::vector<std::byte> b = without_opening(m);
  if (b.size() < 8) return b;
  EXPECT_EQ(read_i32(b, b.size() - 4), 0);  // no gates
  b.erase(b.end() - 4, b.end());
  write_i32(b, 4, version);
  return b;
}

/// One level of lip trees: two feature pixels near the inner lips, one tree of depth 1 whose
/// leaves move every lip point by (+dx, 0) or (-dx, 0) in the lip window's units.
void add_lip_trees(AlignModel& m, float dx) {
  for (int k = 0; k < vision::kLipPoints; ++k) {
    const double a = 2 * M_PI * k / vision::kLipPoints;
    m.lip_mean[static_cast<std::size_t>(k)] = {0.5 + 0.3 * std::cos(a), 0.5 + 0.1 * std::sin(a)};
  }
  vision::ErtLevel lv;
  lv.anchor = {13, 17};  // inner-lip points 61 and 65
  lv.delta = {{0.0, 0.02}, {0.0, -0.02}};
  lv.depth = 1;
  lv.splits = {{0, 1, 5.0f}};
  std::vector<float> leaves(2 * 2 * vision::kLipPoints, 0.0f);
  for (int k = 0; k < vision::kLipPoints; ++k) {
    leaves[static_cast<std::size_t>(2 * k)] = dx;
    leaves[static_cast<std::size_t>(2 * vision::kLipPoints + 2 * k)] = -dx;
  }
  lv.set_leaves(leaves);
  m.lip_scale = 1.5;
  m.lips = {lv};
}

TEST(AlignModel, Version6FilesAreReadWithoutLipTrees) {
  AlignModel m = AlignModel::builtin();
  add_lip_trees(m, 0.05f);
  const std::vector<std::byte> b = without_lips(m);
  const AlignModel v6 = AlignModel::parse(b);
  EXPECT_FALSE(v6.has_lips());
  EXPECT_EQ(v6.has_opening(), AlignModel::builtin().has_opening());
  EXPECT_EQ(v6.serialize(),
            m.serialize());  // written back in the current version, with no lip trees
}

TEST(AlignModel, LipTreesRoundTripMoveOnlyTheLipsAndBadOnesAreRefusedByName) {
  AlignModel m = AlignModel::builtin();
  add_lip_trees(m, 0.05f);
  m.opening_trees = {};
  m.check();
  const AlignModel back = AlignModel::parse(m.serialize());
  ASSERT_TRUE(back.has_lips());
  EXPECT_EQ(back.serialize(), m.serialize());
  EXPECT_EQ(back.lip_scale, 1.5);
  // lip_fit: the lips alone, all by one of the two leaves (x 1.5 x the corner distance).
  cv::Mat img(240, 320, CV_8UC3, cv::Scalar(90, 120, 170));
  const vision::RgbView v = io::view_of(img);
  vision::AlignScratch s;
  s.reserve(back);
  const vision::Shape68 shape = vision::place_mean_shape(back, vision::Window{160.0, 120.0, 150.0});
  vision::Shape68 lipped = shape;
  ASSERT_TRUE(vision::lip_fit(v, back, s, lipped));
  const vision::Window w = vision::lip_window(back, shape);
  EXPECT_NEAR(w.side, 1.5 * std::hypot(shape[54].x - shape[48].x, shape[54].y - shape[48].y), 1e-9);
  for (std::size_t k = 0; k < 48; ++k) EXPECT_EQ(lipped[k].x, shape[k].x) << k;
  // A flat image: grey(a) - grey(b) = 0 <= 5, the right leaf (-dx); the points are the lip
  // mean's in the window, moved.
  for (int k = 0; k < vision::kLipPoints; ++k) {
    const vision::PointF mean = back.lip_mean[static_cast<std::size_t>(k)];
    const vision::PointF p = lipped[static_cast<std::size_t>(48 + k)];
    EXPECT_NEAR(p.x, w.cx - w.side / 2 + (mean.x - 0.05) * w.side, 0.01) << k;
    EXPECT_NEAR(p.y, w.cy - w.side / 2 + mean.y * w.side, 0.01) << k;
  }
  // A degenerate mouth (the corners on one another): false, the shape as it was.
  vision::Shape68 flat = shape;
  for (std::size_t k = 48; k < 68; ++k) flat[k] = flat[48];
  vision::Shape68 kept = flat;
  EXPECT_FALSE(vision::lip_fit(v, back, s, kept));
  EXPECT_EQ(kept[60].x, flat[60].x);
  // No lip trees: true, nothing moves.
  AlignModel none = AlignModel::builtin();
  none.lips.clear();
  vision::Shape68 same = shape;
  EXPECT_TRUE(vision::lip_fit(v, none, s, same));
  EXPECT_EQ(same[62].y, shape[62].y);
  // An anchor beyond the 20 lip points, a bad lip_scale, a level count out of range.
  AlignModel anchor = m;
  anchor.lips[0].anchor[1] = 20;
  EXPECT_THROW(anchor.check(), ConfigError);
  std::vector<std::byte> b = m.serialize();
  // lip level count, lip_scale, 20 mean points, then the level's pixel count and first anchor
  // (then 2 x 12 bytes of pixels, tree count and depth, a split, the leaf scale, a basis size
  // of 0 and 2 x 40 int16 leaves; and the opening tree count after them: the model's own is 0
  // bytes of trees)
  ASSERT_FALSE(m.has_opening_trees());
  const std::size_t at = b.size() - (4 + 4 + 8 * 20 + 4 + 12 * 2 + 8 + 12 + 4 + 4 + 2 * 80) - 4;
  ASSERT_EQ(read_i32(b, at), 1);
  std::vector<std::byte> bad_anchor = b;
  write_i32(bad_anchor, at + 4 + 4 + 8 * 20 + 4 + 12, 25);
  EXPECT_TRUE(contains(parse_error(bad_anchor), "feature anchor 25 is not 0..19"))
      << parse_error(bad_anchor);
  std::vector<std::byte> bad_scale = b;
  const float zero = 0.0f;
  std::memcpy(bad_scale.data() + at + 4, &zero, 4);
  EXPECT_TRUE(contains(parse_error(bad_scale), "lip_scale")) << parse_error(bad_scale);
  std::vector<std::byte> bad_count = b;
  write_i32(bad_count, at, 40);
  EXPECT_TRUE(contains(parse_error(bad_count), "lip tree level count 40"))
      << parse_error(bad_count);
}

/// One opening tree of depth 1: feature 0 on the middle inner-lip gap's midpoint (anchor 21,
/// between points 62 and 66), feature 1 half a mouth width above the left corner (anchor 0,
/// offset (0, -0.5) in the mouth's frame); a gap darker than that skin by more than 30 grey
/// levels reaches the first leaf (`dark`), else the second (`light`).
void add_opening_trees(AlignModel& m, float dark, float light) {
  vision::ErtLevel lv;
  lv.anchor = {21, 0};
  lv.delta = {{0.0, 0.0}, {0.0, -0.5}};
  lv.depth = 1;
  lv.splits = {{1, 0, 30.0f}};  // grey(skin) - grey(gap) > 30
  lv.set_leaves(std::vector<float>{dark, light});
  m.opening_trees = lv;
  m.opening_tree_raise = 1.0;  // raised as much as the leaves say
}

TEST(AlignModel, Version7FilesAreReadWithoutOpeningTrees) {
  AlignModel m = AlignModel::builtin();
  add_opening_trees(m, 0.2f, 0.05f);
  const std::vector<std::byte> b = without_opening_trees(m);
  const AlignModel v7 = AlignModel::parse(b);
  EXPECT_FALSE(v7.has_opening_trees());
  EXPECT_EQ(v7.has_lips(), AlignModel::builtin().has_lips());
  EXPECT_EQ(v7.serialize(), m.serialize());  // written back in the current version
}

TEST(AlignModel, Version8FilesAreReadWithoutLeafBasesAndABasisNeedsVersion9) {
  AlignModel m = AlignModel::builtin();
  expand_bases(m);
  const AlignModel v8 = AlignModel::parse(m.serialize(8));
  for (const vision::ErtLevel& lv : v8.ert) EXPECT_EQ(lv.components, 0);
  EXPECT_EQ(v8.serialize(), m.serialize());  // written back in version 9, with no bases
  EXPECT_NE(m.serialize(8), m.serialize());  // version 9 holds a basis size per level
  EXPECT_THROW((void)m.serialize(7), ConfigError);
  // A level with a basis cannot be written in version 8.
  m.ert[0].components = 1;
  m.ert[0].basis.assign(2 * vision::kShapePoints, 0.0f);
  m.ert[0].leaves = std::vector<std::int16_t>(m.ert[0].trees() << m.ert[0].depth, 0);
  ASSERT_NO_THROW(m.check());
  EXPECT_THROW((void)m.serialize(8), ConfigError);
  EXPECT_EQ(AlignModel::parse(m.serialize()).ert[0].components, 1);
}

TEST(AlignModel, OpeningTreesReadTheMouthsPixelsRoundTripAndBadOnesAreRefusedByName) {
  AlignModel m = AlignModel::builtin();
  add_opening_trees(m, 0.2f, 0.05f);
  m.check();
  const AlignModel back = AlignModel::parse(m.serialize());
  ASSERT_TRUE(back.has_opening_trees());
  EXPECT_EQ(back.serialize(), m.serialize());
  EXPECT_EQ(back.opening_trees.leaves, m.opening_trees.leaves);
  // The anchors: the 20 lip points, then the inner-lip pairs' midpoints.
  cv::Mat img(240, 320, CV_8UC3, cv::Scalar(150, 150, 150));
  const vision::Shape68 shape = vision::place_mean_shape(back, vision::Window{160.0, 120.0, 150.0});
  EXPECT_EQ(vision::opening_anchor(shape, 0).x, shape[48].x);
  EXPECT_EQ(vision::opening_anchor(shape, 19).y, shape[67].y);
  EXPECT_DOUBLE_EQ(vision::opening_anchor(shape, 20).y, (shape[61].y + shape[67].y) / 2);
  EXPECT_DOUBLE_EQ(vision::opening_anchor(shape, 21).x, (shape[62].x + shape[66].x) / 2);
  EXPECT_DOUBLE_EQ(vision::opening_anchor(shape, 22).y, (shape[63].y + shape[65].y) / 2);
  // A uniform face: the second leaf; a dark gap: the first. The opening is the one without
  // the trees plus the leaf (int16 steps of the larger leaf / 32767).
  vision::AlignScratch s;
  s.reserve(back);
  const double without = vision::mouth_opening(io::view_of(img), back, shape, s, false);
  ASSERT_TRUE(std::isfinite(without));
  EXPECT_NEAR(vision::mouth_opening(io::view_of(img), back, shape, s), without + 0.05, 1e-4);
  const vision::PointF gap = vision::opening_anchor(shape, 21);
  cv::circle(img, cv::Point(static_cast<int>(gap.x), static_cast<int>(gap.y)), 2,
             cv::Scalar(40, 40, 40), cv::FILLED);
  std::array<float, 2> px{};
  ASSERT_TRUE(vision::opening_tree_pixels(io::view_of(img), back.opening_trees, shape, px));
  EXPECT_EQ(px[0], 40.0f);
  EXPECT_EQ(px[1], 150.0f);
  // (the regressor reads the dark gap too)
  const double dark = vision::mouth_opening(io::view_of(img), back, shape, s, false);
  EXPECT_NEAR(vision::mouth_reading(io::view_of(img), back, shape, s).opening, dark + 0.2, 1e-4);
  EXPECT_NEAR(vision::opening_tree_sum(back.opening_trees, px), 0.2, 1e-5);
  EXPECT_EQ(back.opening_tree_raise, 1.0);
  // The raise cap: 0.1 at most, and 0 (the trees only lower): raising leaves add nothing,
  // a lowering leaf all it says.
  AlignModel capped = back;
  capped.opening_tree_raise = 0.1;
  EXPECT_NEAR(vision::mouth_opening(io::view_of(img), capped, shape, s), dark + 0.1, 1e-6);
  capped.opening_tree_raise = 0.0;
  EXPECT_NEAR(vision::mouth_opening(io::view_of(img), capped, shape, s), dark, 1e-6);
  AlignModel lowering = capped;
  add_opening_trees(lowering, -0.03f, 0.05f);
  lowering.opening_tree_raise = 0.0;
  EXPECT_NEAR(vision::mouth_opening(io::view_of(img), lowering, shape, s),
              std::max(0.0, dark - 0.03), 1e-4);
  // The offsets turn with the mouth: a face turned by 90 degrees reads the same pixels.
  vision::Shape68 turned = shape;
  for (vision::PointF& p : turned) p = {160.0 - (p.y - 120.0), 120.0 + (p.x - 160.0)};
  cv::Mat timg;
  cv::rotate(img, timg, cv::ROTATE_90_CLOCKWISE);  // 240 x 320 -> 320 x 240, (x, y) -> (239 - y, x)
  for (vision::PointF& p : turned) p = {p.x - 160.0 + 120.0, p.y - 120.0 + 160.0};
  std::array<float, 2> tpx{};
  ASSERT_TRUE(vision::opening_tree_pixels(io::view_of(timg), back.opening_trees, turned, tpx));
  EXPECT_EQ(tpx[0], 40.0f);
  EXPECT_EQ(tpx[1], 150.0f);
  // Pixels outside the image read 0; a degenerate mouth is refused.
  vision::Shape68 away = shape;
  for (vision::PointF& p : away) p = {p.x + 1000.0, p.y};
  ASSERT_TRUE(vision::opening_tree_pixels(io::view_of(img), back.opening_trees, away, px));
  EXPECT_EQ(px[0], 0.0f);
  vision::Shape68 flat = shape;
  flat[54] = flat[48];
  EXPECT_FALSE(vision::opening_tree_pixels(io::view_of(img), back.opening_trees, flat, px));
  EXPECT_TRUE(std::isnan(vision::mouth_opening(io::view_of(img), back, flat, s)));
  // Refused: an anchor beyond the 23, leaves of the wrong count, a count other than 0 or 1.
  AlignModel anchor = m;
  anchor.opening_trees.anchor[1] = vision::kOpeningAnchors;
  EXPECT_THROW(anchor.check(), ConfigError);
  AlignModel leaves = m;
  leaves.opening_trees.leaves.edit().push_back(1);
  EXPECT_THROW(leaves.check(), ConfigError);
  AlignModel raise = m;
  raise.opening_tree_raise = 1.5;
  EXPECT_THROW(raise.check(), ConfigError);
  std::vector<std::byte> b = m.serialize();
  // count, pixel count, 2 x (anchor, offset), tree count, depth, split, scale, basis size (0),
  // 2 int16 leaves, the raise cap
  const std::size_t at = b.size() - (4 + 4 + 2 * 12 + 8 + 12 + 4 + 4 + 2 * 2 + 4);
  std::vector<std::byte> bad_raise = b;
  const float minus = -0.5f;
  std::memcpy(bad_raise.data() + b.size() - 4, &minus, 4);
  EXPECT_TRUE(contains(parse_error(bad_raise), "opening_tree_raise")) << parse_error(bad_raise);
  ASSERT_EQ(read_i32(b, at), 1);
  std::vector<std::byte> bad_count = b;
  write_i32(bad_count, at, 2);
  EXPECT_TRUE(contains(parse_error(bad_count), "opening tree count 2")) << parse_error(bad_count);
  std::vector<std::byte> bad_anchor = b;
  write_i32(bad_anchor, at + 8 + 12, 23);
  EXPECT_TRUE(contains(parse_error(bad_anchor), "feature anchor 23 is not 0..22"))
      << parse_error(bad_anchor);
}

TEST(AlignModel, Version5FilesAreReadWithoutTheOpeningRegressor) {
  AlignModel m = AlignModel::builtin();
  const std::vector<std::byte> b = without_opening(m);
  const AlignModel v5 = AlignModel::parse(b);
  EXPECT_FALSE(v5.has_opening());
  EXPECT_EQ(v5.scan_gate.size(), AlignModel::builtin().scan_gate.size());
  EXPECT_EQ(v5.serialize(),
            m.serialize());  // written back in the current version, with no regressor
}

TEST(AlignModel, TheOpeningRegressorRoundTripsAndABadOneIsRefusedByName) {
  AlignModel m = AlignModel::builtin();
  m.lips.clear();  // their bytes would follow the regressor's
  m.opening_trees = {};
  m.opening.rows = vision::opening_input_length(m) + 1;
  m.opening.cols = 1;
  m.opening.w.edit().assign(static_cast<std::size_t>(m.opening.rows), 0.0f);
  m.opening.w.edit().back() = 0.3f;  // the bias alone: every mouth reads 0.3 more than its points
  const AlignModel back = AlignModel::parse(m.serialize());
  ASSERT_TRUE(back.has_opening());
  EXPECT_EQ(back.opening.w, m.opening.w);
  // The count field: 0 or 1 only.
  std::vector<std::byte> b = m.serialize();
  // count, descriptor layout (3 x int32), scale (float32), rows, cols, weights, lip level
  // count, opening tree count
  const std::size_t at = b.size() - 4 - 4 - 4 * m.opening.w.size() - 8 - 4 - 12 - 4;
  ASSERT_EQ(read_i32(b, at), 1);
  write_i32(b, at, 2);
  EXPECT_TRUE(contains(parse_error(b), "opening regressor count 2")) << parse_error(b);
  // A regressor of the wrong size, a bad layout or scale.
  AlignModel wrong = m;
  wrong.opening.rows -= 1;
  wrong.opening.w.edit().pop_back();
  EXPECT_THROW(wrong.check(), ConfigError);
  AlignModel layout = m;
  layout.opening_spec.cell = 5;  // 32 is no multiple of 5
  EXPECT_THROW(layout.check(), ConfigError);
  AlignModel scale = m;
  scale.opening_scale = 0.0;
  EXPECT_THROW(scale.check(), ConfigError);
  std::vector<std::byte> bs = m.serialize();
  const float zero = 0.0f;
  std::memcpy(bs.data() + at + 4 + 12, &zero, 4);
  EXPECT_TRUE(contains(parse_error(bs), "opening_scale")) << parse_error(bs);
  // It is what mouth_reading reports (clamped to 0..1), beside the open score.
  cv::Mat img(240, 320, CV_8UC3, cv::Scalar(90, 120, 170));
  const vision::RgbView v = io::view_of(img);
  vision::AlignScratch s;
  s.reserve(back);
  const vision::Shape68 shape = vision::place_mean_shape(back, vision::Window{160.0, 120.0, 150.0});
  const vision::MouthReading r = vision::mouth_reading(v, back, shape, s);
  EXPECT_NEAR(r.opening, std::clamp(vision::derive(shape).gap_ratio + 0.3, 0.0, 1.0), 1e-6);
  EXPECT_EQ(r.open_score, vision::open_score(v, back, shape, s));
  AlignModel big = back;
  big.opening.w.edit().back() = 7.0f;
  EXPECT_EQ(vision::mouth_reading(v, big, shape, s).opening, 1.0);
  // Without a regressor (and opening trees): the points' own gap ratio.
  AlignModel none = AlignModel::builtin();
  none.opening = {};
  none.opening_trees = {};
  EXPECT_EQ(vision::mouth_reading(v, none, shape, s).opening, vision::derive(shape).gap_ratio);
}

TEST(AlignModel, Version4FilesAreReadWithoutScanGates) {
  AlignModel m = AlignModel::builtin();
  const std::vector<std::byte> b = without_gates(m, 4);
  const AlignModel v4 = AlignModel::parse(b);
  EXPECT_FALSE(v4.has_scan_gate());
  EXPECT_EQ(v4.serialize(), m.serialize());  // written back in the current version, with no gates
  // A version-4 file with the gate count still at its end: trailing bytes, refused.
  std::vector<std::byte> extra = b;
  extra.resize(extra.size() + 4, std::byte{0});
  EXPECT_TRUE(contains(parse_error(extra), "trailing")) << parse_error(extra);
}

TEST(AlignModel, ScanGatesRoundTripAndBadOnesAreRefusedByName) {
  AlignModel m = AlignModel::builtin();
  m.opening = {};  // its bytes would follow the gates, and the lip trees' after them
  m.lips.clear();
  ASSERT_EQ(m.scan_gate.size(), 2u);
  AlignModel edited = m;
  edited.scan_gate[1].w.edit()[5] = 0.75f;
  edited.scan_gate_threshold[0] = -0.5;
  const AlignModel back = AlignModel::parse(edited.serialize());
  EXPECT_EQ(back.scan_gate[1].w[5], 0.75f);
  EXPECT_EQ(back.scan_gate_threshold[0], -0.5);
  // The gate count: after the trees, then per gate rows, cols, weights and a threshold, then
  // the opening regressor's count, the lip level count and the opening tree count.
  m.opening_trees = {};
  std::vector<std::byte> b = m.serialize();
  std::size_t tail = 0;
  for (const LinearMap& g : m.scan_gate) tail += 8 + 4 * g.w.size() + 4;
  const std::size_t at = b.size() - 4 - tail - 4 - 4 - 4;  // the three counts (0) are last
  ASSERT_EQ(read_i32(b, at), 2);
  for (std::int32_t bad : {-1, 4}) {  // the model has 3 global stages
    write_i32(b, at, bad);
    const std::string e = parse_error(b);
    EXPECT_TRUE(contains(e, "scan gate count " + std::to_string(bad))) << e;
  }
  write_i32(b, at, 1);  // one gate, then the second one's bytes are read as what follows
  const std::string left_over = parse_error(b);
  EXPECT_TRUE(contains(left_over, "opening regressor count") || contains(left_over, "trailing"))
      << left_over;
  // check(): a threshold missing or not finite, a gate of the wrong size, more gates than
  // global stages.
  AlignModel e1 = m;
  e1.scan_gate_threshold.pop_back();
  EXPECT_THROW(e1.check(), ConfigError);
  AlignModel e2 = m;
  e2.scan_gate_threshold[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(e2.check(), ConfigError);
  AlignModel e3 = m;
  e3.scan_gate[0].rows -= 1;
  e3.scan_gate[0].w.edit().pop_back();
  EXPECT_THROW(e3.check(), ConfigError);
  AlignModel e4 = m;
  while (e4.scan_gate.size() <= e4.global_stages()) {
    e4.scan_gate.push_back(e4.scan_gate[0]);
    e4.scan_gate_threshold.push_back(0.0);
  }
  EXPECT_THROW(e4.check(), ConfigError);
}

TEST(AlignModel, Version3FilesAreReadWithoutTheOpenShape) {
  // A version-3 file: the built-in model with a mouth-descriptor-only open score and no scan
  // gates, written, then with the version field set to 3 and the open_shape field taken out.
  AlignModel m = AlignModel::builtin();
  m.open_shape = 0;
  m.open.rows = m.mouth_spec.length() + 1;
  m.open.w.edit().assign(static_cast<std::size_t>(m.open.rows), 0.25f);
  std::vector<std::byte> b = without_gates(m, 3);
  const std::size_t at = open_shape_offset(m, b);
  ASSERT_GT(at, 0u);
  b.erase(b.begin() + static_cast<long>(at), b.begin() + static_cast<long>(at) + 4);
  const AlignModel v3 = AlignModel::parse(b);
  EXPECT_EQ(v3.open_shape, 0);
  EXPECT_FALSE(v3.has_scan_gate());
  EXPECT_EQ(v3.open.rows, m.mouth_spec.length() + 1);
  EXPECT_EQ(v3.open.w, m.open.w);
  EXPECT_EQ(v3.serialize(), m.serialize());  // written back in the current version
  EXPECT_NO_THROW(v3.check());
}

TEST(AlignModel, ParseRejectsABadOpenShapeAndAMismatchedOpenScore) {
  const AlignModel& m = AlignModel::builtin();
  ASSERT_EQ(m.open_shape, 1);  // the shipped model reads the lip points
  EXPECT_EQ(m.open.rows, m.mouth_spec.length() + vision::kOpenShapeFeatures + 1);
  std::vector<std::byte> b = m.serialize();
  const std::size_t at = open_shape_offset(m, b);
  ASSERT_GT(at, 0u);
  write_i32(b, at, 2);
  EXPECT_TRUE(contains(parse_error(b), "open shape 2")) << parse_error(b);
  write_i32(b, at, 0);  // no shape features, but an open score sized for them
  EXPECT_TRUE(contains(parse_error(b), "open score")) << parse_error(b);
  AlignModel edited = m;
  edited.open_shape = 0;
  EXPECT_THROW(edited.check(), ConfigError);
}

TEST(AlignModel, ParseRejectsTruncationAnywhere) {
  const auto full = AlignModel::builtin().serialize();
  for (std::size_t keep :
       {std::size_t{0}, std::size_t{3}, std::size_t{4}, std::size_t{8}, std::size_t{30},
        full.size() / 3, full.size() / 2, full.size() - 5, full.size() - 1}) {
    const std::vector<std::byte> cut(full.begin(), full.begin() + static_cast<long>(keep));
    const std::string e = parse_error(cut);
    EXPECT_TRUE(contains(e, "truncated")) << keep << " of " << full.size() << ": " << e;
    EXPECT_TRUE(contains(e, "face alignment model")) << e;
  }
}

TEST(AlignModel, ParseRejectsTrailingBytes) {
  auto b = AlignModel::builtin().serialize();
  b.push_back(std::byte{0});
  EXPECT_TRUE(contains(parse_error(b), "trailing")) << parse_error(b);
}

TEST(AlignModel, ParseRejectsANonFiniteWeightOrNumber) {
  const float bad[] = {std::numeric_limits<float>::quiet_NaN(),
                       std::numeric_limits<float>::infinity(),
                       -std::numeric_limits<float>::infinity()};
  for (float v : bad) {
    AlignModel m = AlignModel::builtin();
    m.stages.back().w.edit()[m.stages.back().w.size() / 2] = v;
    std::string e = parse_error(m.serialize());
    EXPECT_TRUE(contains(e, "non-finite")) << e;
    EXPECT_TRUE(contains(e, "stage")) << e;
    m = AlignModel::builtin();
    m.face.w.edit()[0] = v;
    e = parse_error(m.serialize());
    EXPECT_TRUE(contains(e, "face score") && contains(e, "non-finite")) << e;
    m = AlignModel::builtin();
    m.open.w.edit().back() = v;
    e = parse_error(m.serialize());
    EXPECT_TRUE(contains(e, "open score") && contains(e, "non-finite")) << e;
    m = AlignModel::builtin();
    m.face_threshold = static_cast<double>(v);
    e = parse_error(m.serialize());
    EXPECT_TRUE(contains(e, "face threshold") && contains(e, "not a finite")) << e;
    m = AlignModel::builtin();
    m.mean_shape[40].y = static_cast<double>(v);
    e = parse_error(m.serialize());
    EXPECT_TRUE(contains(e, "mean shape") && contains(e, "not a finite")) << e;
  }
}

TEST(AlignModel, ParseRejectsWrongMatrixSizesNamingTheExpectedOnes) {
  {
    AlignModel m = AlignModel::builtin();
    LinearMap& s = m.stages[0];
    const int rows = s.rows;
    s.rows -= 1;
    s.w.edit().resize(static_cast<std::size_t>(s.rows) * static_cast<std::size_t>(s.cols));
    const std::string e = parse_error(m.serialize());
    EXPECT_TRUE(contains(e, "stage is " + std::to_string(rows - 1) + " x 136")) << e;
    EXPECT_TRUE(contains(e, "expected " + std::to_string(rows) + " x 136")) << e;
  }
  {
    AlignModel m = AlignModel::builtin();
    m.stages[0].cols = 2;  // 2 outputs instead of 136 point offsets
    m.stages[0].w.edit().resize(static_cast<std::size_t>(m.stages[0].rows) * 2);
    const std::string e = parse_error(m.serialize());
    EXPECT_TRUE(contains(e, "x 2, expected")) << e;
  }
  {
    AlignModel m = AlignModel::builtin();
    m.face.cols = 2;
    m.face.w.edit().resize(m.face.w.size() * 2);
    const std::string e = parse_error(m.serialize());
    EXPECT_TRUE(contains(e, "face score is")) << e;
    EXPECT_TRUE(contains(e, "expected " + std::to_string(m.face.rows) + " x 1")) << e;
  }
  {
    AlignModel m = AlignModel::builtin();
    m.open.rows += 10;
    m.open.w.edit().resize(static_cast<std::size_t>(m.open.rows));
    const std::string e = parse_error(m.serialize());
    EXPECT_TRUE(contains(e, "open score is")) << e;
  }
}

TEST(AlignModel, ParseRejectsImpossibleLayoutsAndScales) {
  AlignModel m = AlignModel::builtin();
  m.face_spec.cell = 5;  // 32 is not a multiple of 5
  std::string e = parse_error(m.serialize());
  EXPECT_TRUE(contains(e, "face descriptor") && contains(e, "layout")) << e;
  m = AlignModel::builtin();
  m.window_scale = -1.0;
  e = parse_error(m.serialize());
  EXPECT_TRUE(contains(e, "positive")) << e;
  m = AlignModel::builtin();
  m.mouth_scale = 0.0;
  e = parse_error(m.serialize());
  EXPECT_TRUE(contains(e, "mouth_scale")) << e;
}

// ---- descriptor ----------------------------------------------------------------------------

/// A textured colour picture: many flat, sharp-edged discs (values 20..200, so a gain up to
/// 1.25 does not saturate) on a flat background, so that every gradient is an edge.
cv::Mat texture(unsigned seed = 3) {
  cv::Mat img(240, 320, CV_8UC3, cv::Scalar(90, 110, 130));
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> px(0, 319), py(0, 239), rad(4, 25), col(20, 200);
  for (int k = 0; k < 120; ++k)
    cv::circle(img, {px(rng), py(rng)}, rad(rng), cv::Scalar(col(rng), col(rng), col(rng)),
               cv::FILLED);
  return img;
}

std::vector<float> descriptor(const cv::Mat& bgr, const Window& w, const HogSpec& spec,
                              vision::ChannelOrder order = vision::ChannelOrder::bgr) {
  AlignModel m;
  m.face_spec = spec;
  AlignScratch s;
  s.reserve(m);
  std::vector<float> out(static_cast<std::size_t>(spec.length()), -99.0f);
  vision::RgbView v = io::view_of(bgr);
  v.order = order;
  EXPECT_TRUE(vision::window_descriptor(v, w, spec, s, out));
  return out;
}

TEST(WindowDescriptor, HasTheLayoutsLengthAndWritesNothingBeyond) {
  const HogSpec spec{32, 4, 9};
  EXPECT_EQ(spec.cells(), 8);
  EXPECT_EQ(spec.length(), 8 * 8 * 10);
  EXPECT_EQ((HogSpec{16, 4, 9}.length()), 4 * 4 * 10);
  const cv::Mat img = texture();
  AlignModel m;
  AlignScratch s;
  s.reserve(m);
  std::vector<float> out(static_cast<std::size_t>(spec.length()) + 16, -99.0f);
  ASSERT_TRUE(vision::window_descriptor(io::view_of(img), {160, 120, 100}, spec, s, out));
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (i < static_cast<std::size_t>(spec.length())) {
      EXPECT_TRUE(std::isfinite(out[i])) << i;
      EXPECT_NE(out[i], -99.0f) << i;
    } else {
      EXPECT_EQ(out[i], -99.0f) << "wrote past the descriptor at " << i;
    }
  }
  // Histogram entries are clipped to [0, 0.3]; the cell means are z-scores x 0.1 in [-0.3, 0.3].
  for (int i = 0; i < spec.length(); ++i) {
    EXPECT_GE(out[static_cast<std::size_t>(i)], i < 64 * 9 ? 0.0f : -0.3f) << i;
    EXPECT_LE(out[static_cast<std::size_t>(i)], 0.3f) << i;
  }
  // A buffer shorter than the descriptor is refused.
  std::vector<float> short_out(static_cast<std::size_t>(spec.length()) - 1);
  EXPECT_FALSE(vision::window_descriptor(io::view_of(img), {160, 120, 100}, spec, s, short_out));
}

TEST(WindowDescriptor, IsDeterministicAndDependsOnTheWindow) {
  const cv::Mat img = texture();
  const HogSpec spec{32, 4, 9};
  const auto a = descriptor(img, {150, 110, 90}, spec);
  const auto b = descriptor(img, {150, 110, 90}, spec);
  EXPECT_EQ(a, b);
  // The same scratch reused after another window gives the same numbers again.
  AlignModel m;
  AlignScratch s;
  s.reserve(m);
  std::vector<float> c(a.size()), d(a.size());
  ASSERT_TRUE(vision::window_descriptor(io::view_of(img), {150, 110, 90}, spec, s, c));
  ASSERT_TRUE(vision::window_descriptor(io::view_of(img), {60, 60, 40}, spec, s, d));
  ASSERT_TRUE(vision::window_descriptor(io::view_of(img), {150, 110, 90}, spec, s, d));
  EXPECT_EQ(c, d);
  EXPECT_EQ(a, c);
  EXPECT_NE(a, descriptor(img, {170, 110, 90}, spec));
  EXPECT_NE(a, descriptor(img, {150, 110, 120}, spec));
}

TEST(WindowDescriptor, DegenerateWindowsAndInputsReturnFalse) {
  const cv::Mat img = texture();
  const HogSpec spec{32, 4, 9};
  AlignModel m;
  AlignScratch s;
  s.reserve(m);
  std::vector<float> out(static_cast<std::size_t>(spec.length()));
  const auto v = io::view_of(img);
  const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();
  for (const Window& w :
       {Window{160, 120, 3.9}, Window{160, 120, 0}, Window{160, 120, -50}, Window{nan, 120, 50},
        Window{160, nan, 50}, Window{160, 120, nan}, Window{inf, 120, 50}, Window{160, 120, inf}})
    EXPECT_FALSE(vision::window_descriptor(v, w, spec, s, out))
        << w.cx << " " << w.cy << " " << w.side;
  EXPECT_TRUE(vision::window_descriptor(v, {160, 120, 4.0}, spec, s, out));  // the limit
  EXPECT_FALSE(vision::window_descriptor(vision::RgbView{}, {160, 120, 50}, spec, s, out));
  AlignScratch empty;  // not reserved
  EXPECT_FALSE(vision::window_descriptor(v, {160, 120, 50}, spec, empty, out));
}

TEST(WindowDescriptor, WindowsPartlyOutsideTheImageRepeatTheBorder) {
  const cv::Mat img = texture();
  const HogSpec spec{32, 4, 9};
  // Centred on a corner, half outside: a valid, finite descriptor.
  for (const auto& v : descriptor(img, {0, 0, 80}, spec)) EXPECT_TRUE(std::isfinite(v));
  // Entirely outside the frame: every sample repeats the same corner pixel, no gradient.
  const auto far = descriptor(img, {-500, -500, 40}, spec);
  for (int i = 0; i < 64 * 9; ++i) EXPECT_EQ(far[static_cast<std::size_t>(i)], 0.0f) << i;
}

TEST(WindowDescriptor, HistogramsHardlyMoveUnderAUniformBrightnessGain) {
  const cv::Mat img = texture();
  const HogSpec spec{32, 4, 9};
  const std::size_t hist = 64 * 9;  // cells x bins; the cell means follow
  for (double gain : {0.75, 1.25}) {
    cv::Mat scaled;
    img.convertTo(scaled, -1, gain);
    for (const Window& w : {Window{160, 120, 120}, Window{100, 80, 60}}) {
      const auto a = descriptor(img, w, spec), b = descriptor(scaled, w, spec);
      double worst = 0.0, mean_abs = 0.0, energy = 0.0;
      for (std::size_t i = 0; i < hist; ++i) {
        worst = std::max(worst, static_cast<double>(std::fabs(a[i] - b[i])));
        mean_abs += std::fabs(a[i] - b[i]);
        energy += std::fabs(a[i]);
      }
      // The histograms are normalised by their neighbourhood's gradient energy (plus a small
      // constant): a gain moves them by rounding to 8 bits and that constant only. Against
      // the descriptor's own scale (entries up to 0.3): under 0.03 anywhere, 2 % on average.
      EXPECT_LT(worst, 0.03) << gain;
      EXPECT_LT(mean_abs, 0.02 * energy) << gain;
      // ... while a different window's histograms differ by far more (the check can fail).
      const auto other = descriptor(img, {w.cx + w.side / 3, w.cy, w.side}, spec);
      double moved = 0.0;
      for (std::size_t i = 0; i < hist; ++i) moved += std::fabs(a[i] - other[i]);
      EXPECT_GT(moved, 10.0 * mean_abs) << gain;
    }
  }
}

TEST(WindowDescriptor, ChannelOrderOfTheViewDoesNotChangeIt) {
  const cv::Mat bgr = texture(11);
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  for (const HogSpec spec : {HogSpec{32, 4, 9}, HogSpec{16, 4, 9}})
    for (const Window& w : {Window{160, 120, 100}, Window{40, 200, 33}})
      EXPECT_EQ(descriptor(bgr, w, spec, vision::ChannelOrder::bgr),
                descriptor(rgb, w, spec, vision::ChannelOrder::rgb))
          << w.cx << " " << spec.patch;
}

// ---- linear maps, windows, derived points --------------------------------------------------

TEST(LinearMap, ApplyIsWTransposedTimesXWithABiasRow) {
  // 3 inputs + bias, 2 outputs, row-major.
  LinearMap m;
  m.rows = 4;
  m.cols = 2;
  m.w = {1,  2,                             // x0
         -1, 0.5,                           // x1
         3,  -2,                            // x2
         10, 20};                           // bias
  const std::vector<float> x = {2, 0, -1};  // a zero input too
  std::vector<float> y(2, -1.0f);
  m.apply(x, y);
  EXPECT_FLOAT_EQ(y[0], 10 + 2 * 1 + 0 * -1 + -1 * 3);     // 9
  EXPECT_FLOAT_EQ(y[1], 20 + 2 * 2 + 0 * 0.5f + -1 * -2);  // 26
  const std::vector<float> x2 = {0.5f, 4, 2};
  m.apply(x2, y);
  EXPECT_FLOAT_EQ(y[0], 10 + 0.5f - 4 + 6);
  EXPECT_FLOAT_EQ(y[1], 20 + 1 + 2 - 4);
  LinearMap one;
  one.rows = 3;
  one.cols = 1;
  one.w = {0.25f, -2, 7};
  const std::vector<float> x3 = {4, 1.5f};
  EXPECT_DOUBLE_EQ(one.apply1(x3), 7 + 1 - 3);
}

TEST(LinearMap, ApplyAgreesWithADirectSumOnRandomMaps) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1, 1);
  for (int trial = 0; trial < 20; ++trial) {
    LinearMap m;
    m.rows = 1 + trial * 7;
    m.cols = 1 + trial % 5;
    m.w.edit().resize(static_cast<std::size_t>(m.rows * m.cols));
    for (float& v : m.w.edit()) v = u(rng);
    std::vector<float> x(static_cast<std::size_t>(m.rows - 1)), y(static_cast<std::size_t>(m.cols));
    for (float& v : x) v = trial % 3 == 0 ? 0.0f : u(rng);
    m.apply(x, y);
    for (int c = 0; c < m.cols; ++c) {
      double want = m.w[static_cast<std::size_t>((m.rows - 1) * m.cols + c)];
      for (int r = 0; r + 1 < m.rows; ++r)
        want += static_cast<double>(x[static_cast<std::size_t>(r)]) *
                m.w[static_cast<std::size_t>(r * m.cols + c)];
      EXPECT_NEAR(y[static_cast<std::size_t>(c)], want, 1e-4) << trial << " " << c;
      if (m.cols == 1) {
        EXPECT_NEAR(m.apply1(x), want, 1e-9) << trial;
      }
    }
  }
}

TEST(AlignWindows, InitialWindowAndWindowOfAShapeFollowTheirDefinitions) {
  AlignModel m;
  m.init_dx = 0.1;
  m.init_dy = -0.2;
  m.init_side = 1.5;
  const Window w = m.initial_window({100, 50, 80, 120});
  EXPECT_DOUBLE_EQ(w.cx, 100 + 80 * 0.6);
  EXPECT_DOUBLE_EQ(w.cy, 50 + 120 * 0.3);
  EXPECT_DOUBLE_EQ(w.side, 120.0);
  // 68 points on a circle of radius 20 around (200, 100): RMS distance 20.
  Shape68 s;
  for (std::size_t k = 0; k < s.size(); ++k) {
    const double a = 2 * M_PI * static_cast<double>(k) / 68.0;
    s[k] = {200 + 20 * std::cos(a), 100 + 20 * std::sin(a)};
  }
  m.window_scale = 2.5;
  const Window ws = m.window_of(s);
  EXPECT_NEAR(ws.cx, 200, 1e-9);
  EXPECT_NEAR(ws.cy, 100, 1e-9);
  EXPECT_NEAR(ws.side, 50, 1e-9);
  // The mean shape placed in a window: centre + mean_shape x side.
  const Shape68 placed = vision::place_mean_shape(AlignModel::builtin(), {300, 200, 150});
  EXPECT_DOUBLE_EQ(placed[30].x, 300 + AlignModel::builtin().mean_shape[30].x * 150);
  EXPECT_DOUBLE_EQ(placed[8].y, 200 + AlignModel::builtin().mean_shape[8].y * 150);
}

TEST(OpenDescriptor, ShapePartIsTheLipsInTheMouthFrameAndIgnoresPoseAndSize) {
  const AlignModel& m = AlignModel::builtin();
  ASSERT_EQ(m.open_shape, 1);
  const auto f = io::render_synthetic_face(io::SyntheticFaceParams{});
  const vision::RgbView v = io::view_of(f.bgr);
  vision::AlignScratch s;
  s.reserve(m);
  // A hand-made shape: the mean shape in a window, lips set by hand.
  vision::Shape68 a = vision::place_mean_shape(m, {320, 240, 300});
  for (std::size_t k = 48; k < 68; ++k) {
    const double i = static_cast<double>(k - 48);
    a[k] = {300.0 + 2.0 * i, 300.0 + (static_cast<double>(k % 3) - 1.0) * 4.0};
  }
  a[48] = {290, 300};
  a[54] = {330, 300};  // mouth width 40, along +x
  const std::size_t len = static_cast<std::size_t>(m.mouth_spec.length());
  std::vector<float> out(static_cast<std::size_t>(vision::open_input_length(m)), -99.0f);
  ASSERT_EQ(out.size(), len + vision::kOpenShapeFeatures);
  ASSERT_TRUE(vision::open_descriptor(v, m, a, s, out));
  PointF c{0, 0};
  for (std::size_t k = 48; k < 68; ++k) c.x += a[k].x / 20, c.y += a[k].y / 20;
  for (std::size_t k = 48; k < 68; ++k) {
    EXPECT_NEAR(out[len + 2 * (k - 48)], (a[k].x - c.x) / 40.0, 1e-5) << k;
    EXPECT_NEAR(out[len + 2 * (k - 48) + 1], (a[k].y - c.y) / 40.0, 1e-5) << k;
  }
  EXPECT_NEAR(out[len + 40], vision::derive(a).gap_ratio, 1e-6);
  // Turned by 30 degrees, scaled by 1.7 and moved: the same shape features.
  const double t = 30.0 * 3.14159265358979 / 180.0, k17 = 1.7;
  vision::Shape68 b;
  for (std::size_t k = 0; k < 68; ++k)
    b[k] = {100 + k17 * (std::cos(t) * a[k].x - std::sin(t) * a[k].y),
            -50 + k17 * (std::sin(t) * a[k].x + std::cos(t) * a[k].y)};
  std::vector<float> out2(out.size());
  ASSERT_TRUE(vision::open_descriptor(v, m, b, s, out2));
  for (std::size_t k = len; k < out.size(); ++k) EXPECT_NEAR(out2[k], out[k], 1e-4) << k;
  // Degenerate mouths (corners on one point, non-finite) and a short output: false.
  vision::Shape68 d = a;
  d[54] = d[48];
  EXPECT_FALSE(vision::open_descriptor(v, m, d, s, out));
  d = a;
  d[54].x = std::nan("");
  EXPECT_FALSE(vision::open_descriptor(v, m, d, s, out));
  std::vector<float> shortv(out.size() - 1);
  EXPECT_FALSE(vision::open_descriptor(v, m, a, s, shortv));
  EXPECT_TRUE(std::isnan(vision::open_score(v, m, d, s)));
}

TEST(DeriveShapePoints, NostrilsMouthEyesAndGapRatioFromTheMarkup) {
  Shape68 s;
  for (auto& p : s) p = {0, 0};
  // Nose base 31..35.
  s[31] = {10, 50};
  s[32] = {14, 52};
  s[33] = {20, 54};
  s[34] = {26, 52};
  s[35] = {30, 50};
  s[36] = {0, 20};   // left eye outer corner
  s[45] = {40, 22};  // right eye outer corner
  // Mouth: corners 48 and 54, 40 px apart; every other lip point at (20, 80) except the
  // inner lips 61..67, which open a gap of 4, 8 and 6 px.
  for (std::size_t k = 48; k < 68; ++k) s[k] = {20, 80};
  s[48] = {0, 80};
  s[54] = {40, 80};
  s[61] = {15, 78};
  s[67] = {15, 82};
  s[62] = {20, 76};
  s[66] = {20, 84};
  s[63] = {25, 77};
  s[65] = {25, 83};
  const vision::ShapePoints d = vision::derive(s);
  EXPECT_DOUBLE_EQ(d.nostril_left.x, 12);
  EXPECT_DOUBLE_EQ(d.nostril_left.y, 51);
  EXPECT_DOUBLE_EQ(d.nostril_right.x, 28);
  EXPECT_DOUBLE_EQ(d.nostril_right.y, 51);
  EXPECT_DOUBLE_EQ(d.nostril_mid.x, 20);
  EXPECT_DOUBLE_EQ(d.nostril_mid.y, (50 + 52 + 54 + 52 + 50) / 5.0);
  EXPECT_DOUBLE_EQ(d.eye_left.x, 0);
  EXPECT_DOUBLE_EQ(d.eye_right.y, 22);
  double mx = 0, my = 0;
  for (std::size_t k = 48; k < 68; ++k) mx += s[k].x, my += s[k].y;
  EXPECT_DOUBLE_EQ(d.mouth.x, mx / 20);
  EXPECT_DOUBLE_EQ(d.mouth.y, my / 20);
  EXPECT_DOUBLE_EQ(d.gap_ratio, (4.0 + 8.0 + 6.0) / 3.0 / 40.0);
  // A mouth of zero width: gap ratio 0, not a division by zero.
  s[54] = s[48];
  EXPECT_EQ(vision::derive(s).gap_ratio, 0.0);
}

TEST(Align, DegenerateStartsReturnFalse) {
  const AlignModel& m = AlignModel::builtin();
  AlignScratch s;
  s.reserve(m);
  const cv::Mat img = texture();
  Shape68 out;
  const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();
  for (const Window& w : {Window{160, 120, 2.0}, Window{160, 120, 0.0}, Window{160, 120, nan},
                          Window{nan, 120, 80}, Window{160, 120, inf}})
    EXPECT_FALSE(vision::align(io::view_of(img), m, w, s, out)) << w.cx << " " << w.side;
  EXPECT_FALSE(vision::align(vision::RgbView{}, m, {160, 120, 80}, s, out));
  EXPECT_TRUE(vision::align(io::view_of(img), m, {160, 120, 80}, s, out));
  for (const PointF& p : out) EXPECT_TRUE(std::isfinite(p.x) && std::isfinite(p.y));
  EXPECT_TRUE(std::isnan(vision::face_score(vision::RgbView{}, m, out, s)));
  EXPECT_TRUE(std::isnan(vision::open_score(vision::RgbView{}, m, out, s)));
}

TEST(Align, RepeatedCallsGiveIdenticalShapesAndScores) {
  const AlignModel& m = AlignModel::builtin();
  AlignScratch s;
  s.reserve(m);
  io::SyntheticFaceParams p;
  p.mouth_open = 1.0;
  const auto f = io::render_synthetic_face(p);
  const auto v = io::view_of(f.bgr);
  Shape68 a, b;
  ASSERT_TRUE(vision::align(v, m, {320, 250, 200}, s, a));
  const double fa = vision::face_score(v, m, a, s), oa = vision::open_score(v, m, a, s);
  ASSERT_TRUE(vision::align(v, m, {100, 100, 60}, s, b));  // something else in between
  ASSERT_TRUE(vision::align(v, m, {320, 250, 200}, s, b));
  EXPECT_TRUE(same_shape(a, b));
  EXPECT_EQ(fa, vision::face_score(v, m, b, s));
  EXPECT_EQ(oa, vision::open_score(v, m, b, s));
}

// ---- the default preset on drawn faces -----------------------------------------------------

double dist(const PointF& a, const cv::Point2d& b) { return std::hypot(a.x - b.x, a.y - b.y); }

io::SyntheticFace drawn(double open = 1.0, double tilt = 0.0, double width = 200.0) {
  io::SyntheticFaceParams p;
  p.mouth_open = open;
  p.tilt_deg = tilt;
  p.face_width_px = width;
  return io::render_synthetic_face(p);
}

vision::DetectionResult run_default(const cv::Mat& bgr) {
  vision::Detector d(vision::DetectorConfig::defaults());
  return d.detect(io::view_of(bgr));
}

/// Tolerance for the learned points on a drawn face: half the drawn nostril-to-mouth
/// distance (39 px on the 200 px face, so 19.5 px = 0.24 IOD). The learned points follow the
/// 300-W markup of real faces (nostrils = the nose base points 31..35, mouth = the mean of
/// the 20 lip points), not the renderer's dark-blob centres, so sub-pixel agreement is not
/// expected (measured at commit 28cb612: nostril midpoint 13.5 px, mouth 13.6 px off on the
/// open 200 px face, mostly downwards); within half that distance a point is unambiguously
/// at its own feature, not the neighbouring one.
double half_nostril_mouth(const io::SyntheticFaceTruth& t) {
  return 0.5 *
         std::hypot(t.mouth_centre.x - t.nostril_centre.x, t.mouth_centre.y - t.nostril_centre.y);
}

void expect_near_truth(const vision::DetectionResult& r, const io::SyntheticFaceTruth& t,
                       const std::string& what) {
  ASSERT_TRUE(r.face_found) << what << ": " << vision::to_string(r.reason);
  ASSERT_TRUE(r.shape_found) << what;
  ASSERT_TRUE(r.nostrils_found) << what;
  const double tol = half_nostril_mouth(t);
  EXPECT_LT(dist(r.nostril_centre, t.nostril_centre), tol) << what;
  EXPECT_LT(dist(r.nostril_left, t.nostril_left), tol) << what;
  EXPECT_LT(dist(r.nostril_right, t.nostril_right), tol) << what;
  EXPECT_LT(r.nostril_left.x, r.nostril_right.x) << what;  // not swapped
  if (r.mouth_found) {
    EXPECT_LT(dist(r.mouth_centre, t.mouth_centre), tol) << what;
  }
  EXPECT_TRUE(
      r.face.contains(static_cast<int>(t.nostril_centre.x), static_cast<int>(t.nostril_centre.y)))
      << what;
}

TEST(DefaultDetector, PresetsSayWhetherTheLearnedAlignmentRuns) {
  EXPECT_TRUE(vision::DetectorConfig::defaults().learned_alignment);
  EXPECT_FALSE(vision::DetectorConfig::thesis().learned_alignment);
  EXPECT_GE(vision::DetectorConfig::defaults().face_candidates, 1);
}

TEST(DefaultDetector, FindsTheFaceNostrilsAndOpenMouthOfTheDrawnFace) {
  const auto f = drawn(1.0);
  const vision::DetectionResult r = run_default(f.bgr);
  EXPECT_EQ(r.reason, vision::Reason::ok) << vision::to_string(r.reason);
  expect_near_truth(r, f.truth, "open, upright");
  ASSERT_TRUE(r.mouth_found);
  EXPECT_TRUE(r.mouth_open);
  EXPECT_GT(r.open_score, AlignModel::builtin().open_threshold);
  EXPECT_GT(r.face_score, AlignModel::builtin().face_threshold);
  EXPECT_FALSE(r.head_down);
  // The derived points are ordered like a face: eyes above nostrils above the mouth.
  EXPECT_LT(r.eye_left.y, r.nostril_centre.y);
  EXPECT_LT(r.eye_right.y, r.nostril_centre.y);
  EXPECT_LT(r.nostril_centre.y, r.mouth_centre.y);
  EXPECT_LT(r.eye_left.x, r.eye_right.x);
  // The face rectangle is the points' bounding box: inside the drawn face's box (+ a margin
  // of a tenth of its width for the jaw points).
  const double margin = 0.1 * f.truth.face_box.width;
  EXPECT_GE(r.face.x, f.truth.face_box.x - margin);
  EXPECT_LE(r.face.x + r.face.width, f.truth.face_box.x + f.truth.face_box.width + margin);
  EXPECT_GE(r.face.y, f.truth.face_box.y - margin);
  EXPECT_LE(r.face.y + r.face.height, f.truth.face_box.y + f.truth.face_box.height + margin);
}

TEST(DefaultDetector, AClosedDrawnMouthIsToldClosed) {
  const auto f = drawn(0.0);
  const vision::DetectionResult r = run_default(f.bgr);
  EXPECT_EQ(r.reason, vision::Reason::mouth_closed) << vision::to_string(r.reason);
  expect_near_truth(r, f.truth, "closed");
  EXPECT_FALSE(r.mouth_open);
  EXPECT_LT(r.open_score, AlignModel::builtin().open_threshold);
}

TEST(DefaultDetector, FramesWithoutAFaceHaveNoFace) {
  std::vector<cv::Mat> frames;
  frames.emplace_back(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));  // flat grey
  frames.emplace_back(480, 640, CV_8UC3, cv::Scalar(70, 100, 150));   // flat skin colour
  for (unsigned seed : {1u, 2u, 3u}) {
    cv::Mat noise(480, 640, CV_8UC3);
    cv::RNG rng(seed);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 256);  // random noise
    frames.push_back(noise);
    cv::Mat skin_noise(480, 640, CV_8UC3);  // skin-coloured noise: the mosaic finds skin
    rng.fill(skin_noise, cv::RNG::NORMAL, cv::Scalar(70, 100, 150), cv::Scalar(20, 20, 20));
    frames.push_back(skin_noise);
  }
  vision::Detector det(vision::DetectorConfig::defaults());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const vision::DetectionResult& r = det.detect(io::view_of(frames[i]));
    EXPECT_FALSE(r.face_found) << i << ": " << vision::to_string(r.reason);
    EXPECT_FALSE(r.shape_found) << i;
    EXPECT_FALSE(r.mouth_open) << i;
    EXPECT_TRUE(r.reason == vision::Reason::no_skin || r.reason == vision::Reason::no_face)
        << i << ": " << vision::to_string(r.reason);
  }
}

TEST(DefaultDetector, ChannelOrderIsHonoured) {
  const auto f = drawn(1.0, 5.0);
  cv::Mat rgb;
  cv::cvtColor(f.bgr, rgb, cv::COLOR_BGR2RGB);
  vision::RgbView v = io::view_of(rgb);
  v.order = vision::ChannelOrder::rgb;
  vision::Detector d(vision::DetectorConfig::defaults());
  const vision::DetectionResult a = run_default(f.bgr);
  const vision::DetectionResult b = d.detect(v);
  ASSERT_TRUE(a.shape_found);
  EXPECT_EQ(a.reason, b.reason);
  EXPECT_TRUE(same_shape(a.shape, b.shape));
  EXPECT_EQ(a.face_score, b.face_score);
  EXPECT_EQ(a.open_score, b.open_score);
}

TEST(DefaultDetector, ManyCandidatesAndOneCandidateAgreeOnASingleFace) {
  const auto f = drawn(1.0);
  vision::DetectorConfig one = vision::DetectorConfig::defaults();
  one.face_candidates = 1;
  vision::DetectorConfig many = vision::DetectorConfig::defaults();
  many.face_candidates = vision::kMaxFaceCandidates;
  vision::Detector d1(one), d2(many);
  const vision::DetectionResult a = d1.detect(io::view_of(f.bgr));
  const vision::DetectionResult b = d2.detect(io::view_of(f.bgr));
  ASSERT_TRUE(a.shape_found);
  EXPECT_TRUE(same_shape(a.shape, b.shape));  // the drawn face is the only skin component
  EXPECT_EQ(a.reason, b.reason);
}

// The next tests state user-visible behaviour that the blob pipeline of the previous default
// preset had on these drawn faces (Detector.* tests in detector_test.cpp, now pinned to
// blob_defaults()); they hold the default preset (learned alignment) to what it does, with the
// learned points' tolerance above.
//
// The open state of the default preset is the learned mouth score, trained on real mouths
// (and 300 drawn faces); on the drawn face it is not monotonic in the drawn opening. Measured
// with the shipped model (commit 271dd3d; open threshold 0.034), reason at openings 0 .. 1 in
// steps of 0.05: at 200 px, 0.3 (open by kSyntheticMouthOpenFrom = 0.25) scores -0.55 and 0.5
// scores -0.17, both told closed (a genuine limitation of the learned default on drawn faces,
// documented in docs/detector.md); 0.7 and every larger opening are told open. The smallest opening
// told open at all of 100, 200 and 300 px is 0.75 (0.6, 0.65 fail at 200 px, 0.7 at 100 px);
// at 150 and 250 px even 0.75 is told closed, while 0.9, 0.95 and 1.0 are told open at every
// size from 100 to 300 px in steps of 50.

TEST(DefaultDetector, MouthOpenAndClosedAreTold) {
  for (double open : {0.0, 0.1}) {
    const vision::DetectionResult r = run_default(drawn(open).bgr);
    EXPECT_EQ(r.reason, vision::Reason::mouth_closed) << open << ", open score " << r.open_score;
    EXPECT_FALSE(r.mouth_open) << open;
  }
  // Not 0.3 or 0.5: told closed by the learned mouth score (see above).
  for (double open : {0.75, 0.8, 0.9, 1.0}) {
    const vision::DetectionResult r = run_default(drawn(open).bgr);
    EXPECT_EQ(r.reason, vision::Reason::ok)
        << open << ": " << vision::to_string(r.reason) << ", open score " << r.open_score;
    EXPECT_TRUE(r.mouth_open) << open;
  }
}

// The open / closed answer reads the opening capped at the 68-point trees' own lips' ratio
// (track_shape) plus align_open_cap; the opening itself is reported as measured.
TEST(DefaultDetector, TheOpenAnswerReadsTheOpeningCappedAtThePointsOwnLipsPlusTheCap) {
  ASSERT_TRUE(AlignModel::builtin().has_lips());
  bool some_capped_closed = false;
  for (double open : {0.3, 0.5, 0.75, 0.9, 1.0}) {
    const cv::Mat bgr = drawn(open).bgr;
    vision::DetectionResult uncapped;
    for (const double cap : {1.0, 0.08, 0.0}) {
      vision::DetectorConfig c = vision::DetectorConfig::defaults();
      c.align_open_cap = cap;
      vision::Detector d(c);
      const vision::DetectionResult r = d.detect(io::view_of(bgr));
      ASSERT_TRUE(r.mouth_found) << open << " " << cap;
      ASSERT_TRUE(std::isfinite(r.opening));
      if (cap == 1.0) {
        uncapped = r;
        EXPECT_EQ(r.mouth_open, r.opening > c.align_open_gap) << open;
        continue;
      }
      EXPECT_EQ(r.opening, uncapped.opening) << open << " " << cap;  // reported as measured
      const double points = vision::derive(r.track_shape).gap_ratio;
      EXPECT_NE(points, vision::derive(r.shape).gap_ratio);  // the lip trees moved the lips
      const double read = std::min(r.opening, points + cap);
      EXPECT_EQ(r.mouth_open, read > c.align_open_gap) << open << " " << cap;
    }
    // A cut between the 68-point lips' ratio and the opening: open uncapped, closed with cap 0.
    const double points = vision::derive(uncapped.track_shape).gap_ratio;
    if (points < uncapped.opening - 0.01) {
      vision::DetectorConfig c = vision::DetectorConfig::defaults();
      c.align_open_gap = (points + uncapped.opening) / 2;
      c.align_open_cap = 1.0;
      EXPECT_TRUE(vision::Detector(c).detect(io::view_of(bgr)).mouth_open) << open;
      c.align_open_cap = 0.0;
      EXPECT_FALSE(vision::Detector(c).detect(io::view_of(bgr)).mouth_open) << open;
      some_capped_closed = true;
    }
  }
  EXPECT_TRUE(some_capped_closed);  // some open drawn mouth's lips read lower on the 68 points
  vision::DetectorConfig c = vision::DetectorConfig::defaults();
  EXPECT_EQ(c.align_open_cap, 0.08);
  vision::set_config_field(c, "align_open_cap", "0.2");
  EXPECT_EQ(c.align_open_cap, 0.2);
  for (const double bad : {-0.1, 1.5, std::nan("")}) {
    c.align_open_cap = bad;
    EXPECT_THROW(c.validate(), ConfigError) << bad;
  }
}

TEST(DefaultDetector, OpenStateDoesNotDependOnDistance) {
  // 0.75: the smallest drawn opening told open at all three sizes (0.6 is told closed at
  // 200 px, see above); 0.9 .. 1.0 at every size.
  for (double w : {100.0, 200.0, 300.0})
    for (double open : {0.75, 1.0}) {
      const auto f = drawn(open, 0.0, w);
      const vision::DetectionResult r = run_default(f.bgr);
      EXPECT_EQ(r.reason, vision::Reason::ok)
          << w << " px, " << open << ": " << vision::to_string(r.reason) << ", open score "
          << r.open_score;
    }
  for (double w : {100.0, 150.0, 200.0, 250.0, 300.0})
    for (double open : {0.9, 0.95}) {
      const vision::DetectionResult r = run_default(drawn(open, 0.0, w).bgr);
      EXPECT_EQ(r.reason, vision::Reason::ok)
          << w << " px, " << open << ", open score " << r.open_score;
    }
}

TEST(DefaultDetector, ClosedDrawnMouthsAreToldClosedFrom150To300Px) {
  for (double w : {150.0, 200.0, 250.0, 300.0})
    for (double open : {0.0, 0.05, 0.1, 0.15, 0.2}) {
      const vision::DetectionResult r = run_default(drawn(open, 0.0, w).bgr);
      EXPECT_EQ(r.reason, vision::Reason::mouth_closed)
          << w << " px, " << open << ": " << vision::to_string(r.reason) << ", open score "
          << r.open_score;
      EXPECT_FALSE(r.mouth_open) << w << " px, " << open;
    }
}

// A closed drawn mouth on a 100 px face (a person about twice as far as the 200 px face) is
// told closed (the linear-only model told it OPEN: safety; it holds since the tree model).
TEST(DefaultDetector, ClosedDrawnMouthOfASmallFaceIsToldClosed) {
  for (double open : {0.0, 0.05, 0.1, 0.15}) {
    const vision::DetectionResult r = run_default(drawn(open, 0.0, 100.0).bgr);
    EXPECT_EQ(r.reason, vision::Reason::mouth_closed)
        << open << ": " << vision::to_string(r.reason) << ", open score " << r.open_score;
    EXPECT_FALSE(r.mouth_open) << open;
  }
}

TEST(DefaultDetector, TiltedFacesUpToThirtyDegreesAreFound) {
  for (double tilt : {-30.0, -15.0, 15.0, 30.0}) {
    const auto f = drawn(1.0, tilt);
    const vision::DetectionResult r = run_default(f.bgr);
    EXPECT_EQ(r.reason, vision::Reason::ok)
        << tilt << ": " << vision::to_string(r.reason) << ", face score " << r.face_score;
    expect_near_truth(r, f.truth, "tilt " + std::to_string(tilt));
  }
}

// Head down on the drawn face. The renderer's pitch only slides the features down inside the
// drawn ellipse; the learned points keep a face's proportions and do not see it as a head drop
// (a genuine limitation, documented in docs/detector.md): measured with the shipped model at pitch
// 0 .. 40 deg, eyes-to-nostrils / face height stays 0.29 .. 0.36, far above
// head_down_h_nose_frac = 0.12, and the pitched face is reported ok with its mouth. Squashing
// the drawn face vertically with cv::resize does not help either (0.31 at 40 % height, or no
// face). So: the thesis's cue (nostrils low in the skin rectangle) is tested on the presets
// that use it, and the learned preset's rule itself by moving its threshold across the measured
// ratio.

TEST(ThesisDetector, HeadDownIsToldOnTheDrawnPitchedFaceAndReportsNoMouth) {
  io::SyntheticFaceParams p;
  p.mouth_open = 1.0;
  p.pitch_deg = 30.0;
  const auto f = io::render_synthetic_face(p);
  for (const vision::DetectorConfig& c :
       {vision::DetectorConfig::thesis(), test::blob_defaults()}) {
    vision::Detector d(c);
    const vision::DetectionResult& r = d.detect(io::view_of(f.bgr));
    EXPECT_EQ(r.reason, vision::Reason::head_down) << vision::to_string(r.reason);
    EXPECT_TRUE(r.head_down);
    EXPECT_FALSE(r.mouth_found);  // the safety part: no mouth to feed
    EXPECT_FALSE(r.mouth_open);
  }
  // ... and the same face upright is not head down (the check can fail both ways).
  p.pitch_deg = 0.0;
  vision::Detector d(vision::DetectorConfig::thesis());
  const vision::DetectionResult& up = d.detect(io::view_of(io::render_synthetic_face(p).bgr));
  EXPECT_EQ(up.reason, vision::Reason::ok) << vision::to_string(up.reason);
  EXPECT_FALSE(up.head_down);
}

TEST(DefaultDetector, HeadDropRuleComparesEyesToNostrilsWithTheFaceHeight) {
  const auto f = drawn(1.0, 10.0);
  const vision::DetectionResult base = run_default(f.bgr);
  ASSERT_EQ(base.reason, vision::Reason::ok) << vision::to_string(base.reason);
  ASSERT_TRUE(base.eyes_found);
  ASSERT_TRUE(base.h_nose_from_eyes);
  // h_nose: the eye midpoint to the nostril midpoint, along the face's downward axis
  // (perpendicular to the eye line), recomputed here from the reported points.
  const double ex = base.eye_right.x - base.eye_left.x, ey = base.eye_right.y - base.eye_left.y;
  const double el = std::hypot(ex, ey);
  const double h = (base.nostril_centre.x - (base.eye_left.x + base.eye_right.x) / 2) * (-ey / el) +
                   (base.nostril_centre.y - (base.eye_left.y + base.eye_right.y) / 2) * (ex / el);
  EXPECT_NEAR(base.h_nose_px, h, 1e-6);
  const double ratio = base.h_nose_px / base.face.height;
  ASSERT_GT(ratio, 0.12);  // the preset's threshold: upright, not head down
  EXPECT_FALSE(base.head_down);
  // The threshold just above the measured ratio: head down, no mouth reported.
  vision::DetectorConfig c = vision::DetectorConfig::defaults();
  c.head_down_h_nose_frac = ratio + 0.01;
  vision::Detector above(c);
  const vision::DetectionResult& r = above.detect(io::view_of(f.bgr));
  EXPECT_EQ(r.reason, vision::Reason::head_down) << vision::to_string(r.reason);
  EXPECT_TRUE(r.head_down);
  EXPECT_FALSE(r.mouth_found);
  EXPECT_FALSE(r.mouth_open);
  EXPECT_TRUE(r.face_found);
  EXPECT_TRUE(same_shape(r.shape, base.shape));  // the same points, only the rule moved
  // Just below: not head down, the open mouth reported.
  c.head_down_h_nose_frac = ratio - 0.01;
  vision::Detector below(c);
  const vision::DetectionResult& r2 = below.detect(io::view_of(f.bgr));
  EXPECT_EQ(r2.reason, vision::Reason::ok) << vision::to_string(r2.reason);
  EXPECT_FALSE(r2.head_down);
  EXPECT_TRUE(r2.mouth_found);
}

TEST(DefaultDetector, TwoFacesPicksTheLargerOne) {
  cv::Mat img(480, 640, CV_8UC3, cv::Scalar(120, 90, 70));
  io::SyntheticFaceParams big, small;
  big.centre_x_px = 420;
  big.face_width_px = 200;
  big.mouth_open = 1.0;
  small.centre_x_px = 120;
  small.face_width_px = 120;
  const auto tb = io::draw_synthetic_face(img, big);
  io::draw_synthetic_face(img, small);
  const vision::DetectionResult r = run_default(img);
  EXPECT_EQ(r.reason, vision::Reason::ok) << vision::to_string(r.reason);
  expect_near_truth(r, tb, "two faces");
}

// ---- the learned path's configuration ------------------------------------------------------

/// The message of the ConfigError that validate() throws ("" when it passes).
std::string validate_error(const vision::DetectorConfig& c) {
  try {
    c.validate();
  } catch (const ConfigError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("wrong exception type: ") + e.what();
  }
  return "";
}

// ---- the scan of the whole frame (align_search_*) -------------------------------------------

/// The frame with red and blue swapped: the alignment reads grey (R + 2 G + B) / 4, the same
/// image, but the skin rule (R > G > B) no longer sees skin where the face is.
cv::Mat red_blue_swapped(const cv::Mat& bgr) {
  cv::Mat out;
  cv::cvtColor(bgr, out, cv::COLOR_BGR2RGB);
  return out;
}

/// A drawn face (params p) on `background`, then red and blue swapped: no skin on the face.
struct SkinlessFace {
  cv::Mat img;
  io::SyntheticFaceTruth truth;
};
SkinlessFace skinless_face(const io::SyntheticFaceParams& p, cv::Scalar background) {
  cv::Mat img(480, 640, CV_8UC3, background);
  const auto t = io::draw_synthetic_face(img, p);
  return {red_blue_swapped(img), t};
}

vision::DetectorConfig without_scan() {
  vision::DetectorConfig c = vision::DetectorConfig::defaults();
  c.align_search_scales = 0;
  return c;
}

TEST(DefaultDetectorScan, FindsADrawnFaceInAFrameWithoutSkin) {
  io::SyntheticFaceParams p;
  p.mouth_open = 1.0;
  const auto [img, t] = skinless_face(p, cv::Scalar(128, 128, 128));  // grey: not skin either
  vision::Detector off(without_scan());
  const vision::DetectionResult& r0 = off.detect(io::view_of(img));
  EXPECT_EQ(r0.skin_blocks, 0);
  ASSERT_FALSE(r0.face_found) << "the skin start should miss this face: "
                              << vision::to_string(r0.reason);
  const vision::DetectionResult r = run_default(img);
  EXPECT_EQ(r.reason, vision::Reason::ok) << vision::to_string(r.reason);
  expect_near_truth(r, t, "no skin, scan");
  EXPECT_TRUE(r.mouth_open);
  EXPECT_GT(r.face_score, AlignModel::builtin().face_threshold);
}

TEST(DefaultDetectorScan, FindsTheFaceWhenTheSkinStartLandsOnSomethingElse) {
  // A skin-coloured panel larger than the face on the left; the face (red / blue swapped, so
  // not skin to the rule) on the right: the skin start and its retries land on the panel.
  io::SyntheticFaceParams p;
  p.centre_x_px = 450;
  p.face_width_px = 180;
  p.mouth_open = 0.0;
  auto [img, t] = skinless_face(p, cv::Scalar(150, 120, 100));
  cv::rectangle(img, cv::Rect(20, 60, 260, 360), cv::Scalar(70, 100, 150), cv::FILLED);
  vision::Detector off(without_scan());
  const vision::DetectionResult& r0 = off.detect(io::view_of(img));
  ASSERT_GT(r0.skin_blocks, 0);
  ASSERT_FALSE(r0.face_found) << vision::to_string(r0.reason);
  const vision::DetectionResult r = run_default(img);
  EXPECT_EQ(r.reason, vision::Reason::mouth_closed) << vision::to_string(r.reason);
  expect_near_truth(r, t, "panel + face, scan");
  EXPECT_FALSE(r.mouth_open);
}

TEST(DefaultDetectorScan, FaceFreeFramesStayFaceFreeAtEveryScanSetting) {
  // Landscape, portrait and tiny frames; windows from a quarter of the width to larger than
  // the frame; grids far too fine for kMaxSearchWindows; the thesis's dark-area open rule,
  // which reads the pixels of the coarse rectangle (a window partly outside the frame must
  // not take it outside). Run under ASan by SANITIZE=1 scripts/test.sh.
  cv::RNG rng(7);
  std::vector<cv::Mat> frames;
  for (const cv::Size size : {cv::Size(640, 480), cv::Size(480, 640), cv::Size(16, 16)}) {
    cv::Mat noise(size, CV_8UC3);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
    frames.push_back(noise);
  }
  frames.emplace_back(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
  for (int scales : {1, 2, 6})
    for (double min_side : {0.25, 1.0})
      for (double step : {0.4, 0.1})
        for (int rule : {0, 1}) {
          vision::DetectorConfig c = vision::DetectorConfig::defaults();
          c.align_search_scales = scales;
          c.align_search_min_side = min_side;
          c.align_search_step = step;
          c.align_search_keep = scales == 6 ? vision::kMaxSearchKeep : 1;
          c.align_open_rule = rule;
          vision::Detector d(c);
          for (std::size_t i = 0; i < frames.size(); ++i) {
            const vision::DetectionResult& r = d.detect(io::view_of(frames[i]));
            const std::string what =
                std::to_string(scales) + " sizes from " + std::to_string(min_side) + ", step " +
                std::to_string(step) + ", rule " + std::to_string(rule) + ", frame " +
                std::to_string(i) + ": " + std::string(vision::to_string(r.reason));
            EXPECT_FALSE(r.face_found) << what;
            EXPECT_FALSE(r.mouth_open) << what;
          }
        }
  // A frame without skin that the scan finds nothing in still says no_skin.
  vision::Detector d(vision::DetectorConfig::defaults());
  EXPECT_EQ(d.detect(io::view_of(frames[3])).reason, vision::Reason::no_skin);
}

TEST(DefaultDetectorScan, AFineGridStillCoversTheWholeFrame) {
  // A face low in a frame without skin; a step of 0.1 would make 651 windows of the first size
  // alone: the grid is spread wider to fit its share of kMaxSearchWindows, not cut off at the
  // top rows.
  io::SyntheticFaceParams p;
  p.centre_x_px = 470;
  p.centre_y_px = 330;
  p.face_width_px = 170;
  p.mouth_open = 1.0;
  const auto [img, t] = skinless_face(p, cv::Scalar(128, 128, 128));
  for (int rule : {0, 1}) {
    vision::DetectorConfig c = vision::DetectorConfig::defaults();
    c.align_search_step = 0.1;
    c.align_open_rule = rule;
    vision::Detector d(c);
    const vision::DetectionResult& r = d.detect(io::view_of(img));
    expect_near_truth(r, t, "fine grid, rule " + std::to_string(rule));
    EXPECT_GE(r.coarse_face.x, 0);
    EXPECT_GE(r.coarse_face.y, 0);
    EXPECT_LE(r.coarse_face.x + r.coarse_face.width, img.cols);
    EXPECT_LE(r.coarse_face.y + r.coarse_face.height, img.rows);
  }
}

TEST(ScanWindows, TheDefaultGridIs72WindowsCentredOnA640x480Frame) {
  std::array<Window, vision::kMaxSearchWindows> w;
  const vision::DetectorConfig c = vision::DetectorConfig::defaults();
  const int n = vision::scan_windows(640, 480, c.align_search_scales, c.align_search_min_side,
                                     c.align_search_step, w);
  ASSERT_EQ(n, 72);
  // First size: side 160, step 64: 8 x 6 windows; second: side 213.3, step 85.3: 6 x 4.
  EXPECT_DOUBLE_EQ(w[0].side, 160.0);
  EXPECT_NEAR(w[48].side, 640.0 / 3.0, 1e-9);
  EXPECT_NEAR(w[0].cx + w[7].cx, 640.0, 1e-9);  // each size's grid is centred
  EXPECT_NEAR(w[0].cy + w[47].cy, 480.0, 1e-9);
  EXPECT_NEAR(w[1].cx - w[0].cx, 64.0, 1e-9);
  // A share too small for the grid spreads it wider; nothing for an empty output or no sizes.
  std::array<Window, 10> few;
  const int m = vision::scan_windows(640, 480, 2, 0.25, 0.4, few);
  EXPECT_LE(m, 10);
  EXPECT_GE(m, 2);
  EXPECT_EQ(vision::scan_windows(640, 480, 0, 0.25, 0.4, w), 0);
  EXPECT_EQ(vision::scan_windows(640, 480, 2, 0.25, 0.4, std::span<Window>()), 0);
  EXPECT_EQ(vision::scan_windows(0, 480, 2, 0.25, 0.4, w), 0);
}

// align_recording runs the stages as align_from does and hands out each stage's input: the
// first is the descriptor at the start, the shape ends where align_from's ends; an output too
// short for the inputs is refused.
TEST(AlignRecording, RecordsEachStagesInputAndEndsWhereAlignFromEnds) {
  const AlignModel& m = AlignModel::builtin();
  io::SyntheticFaceParams p;
  const cv::Mat img = io::render_synthetic_face(p).bgr;
  const vision::RgbView v = io::view_of(img);
  const Window start{320, 250, 260};
  const std::size_t G = 2;
  ASSERT_GE(m.global_stages(), G);
  const auto len0 = static_cast<std::size_t>(vision::stage_input_length(m, 0));
  const auto len1 = static_cast<std::size_t>(vision::stage_input_length(m, 1));
  vision::AlignScratch s;
  s.reserve(m);
  std::vector<float> inputs(len0 + len1);
  Shape68 rec = vision::place_mean_shape(m, start);
  ASSERT_TRUE(vision::align_recording(v, m, G, s, rec, inputs));
  Shape68 plain = vision::place_mean_shape(m, start);
  std::vector<float> first(len0);
  ASSERT_TRUE(vision::stage_descriptor(v, m, 0, plain, s, first));
  EXPECT_TRUE(std::equal(first.begin(), first.end(), inputs.begin()));
  ASSERT_TRUE(vision::align_from(v, m, 0, 1, s, plain));
  std::vector<float> second(len1);
  ASSERT_TRUE(vision::stage_descriptor(v, m, 1, plain, s, second));
  EXPECT_TRUE(
      std::equal(second.begin(), second.end(), inputs.begin() + static_cast<std::ptrdiff_t>(len0)));
  ASSERT_TRUE(vision::align_from(v, m, 1, 1, s, plain));
  for (std::size_t k = 0; k < plain.size(); ++k) {
    EXPECT_EQ(rec[k].x, plain[k].x) << k;
    EXPECT_EQ(rec[k].y, plain[k].y) << k;
  }
  std::vector<float> short_inputs(len0 + len1 - 1);
  Shape68 sh = vision::place_mean_shape(m, start);
  EXPECT_FALSE(vision::align_recording(v, m, G, s, sh, short_inputs));
  EXPECT_FALSE(vision::align_recording(v, m, G, s, sh, std::span<float>()));
}

/// The built-in model with its first scan gate's threshold set to `t`.
std::shared_ptr<const AlignModel> gate_at(double t) {
  auto m = std::make_shared<AlignModel>(AlignModel::builtin());
  m->scan_gate_threshold[0] = t;
  return m;
}

TEST(DefaultDetectorScan, TheGatesTurnWindowsAwayAndAGateThatPassesAllChangesNothing) {
  io::SyntheticFaceParams p;
  p.mouth_open = 1.0;
  const auto [img, t] = skinless_face(p, cv::Scalar(128, 128, 128));
  vision::DetectorConfig c = vision::DetectorConfig::defaults();
  c.align_search_gate = false;
  vision::Detector ungated(c);
  const vision::DetectionResult a = ungated.detect(io::view_of(img));
  ASSERT_TRUE(a.face_found) << vision::to_string(a.reason);
  EXPECT_EQ(a.search_windows, 72);
  EXPECT_EQ(a.search_gated, 0);
  // The default preset does not use the gates.
  EXPECT_EQ(run_default(img).search_gated, 0);
  // The shipped gates: the face is still found, and some windows were turned away.
  vision::DetectorConfig cg = vision::DetectorConfig::defaults();
  cg.align_search_gate = true;
  vision::Detector gated(cg);
  const vision::DetectionResult g = gated.detect(io::view_of(img));
  expect_near_truth(g, t, "no skin, gated scan");
  EXPECT_EQ(g.search_windows, 72);
  EXPECT_GT(g.search_gated, 0);
  EXPECT_LT(g.search_gated, 72);
  // Gate 1 passing every window, gate 2 off: what the ungated scan found, bit for bit.
  auto all = std::make_shared<AlignModel>(AlignModel::builtin());
  all->scan_gate.resize(1);
  all->scan_gate_threshold = {-1e30};
  vision::DetectorConfig ca = cg;
  ca.align_model = all;
  vision::Detector d_all(ca);
  const vision::DetectionResult b = d_all.detect(io::view_of(img));
  EXPECT_EQ(b.search_gated, 0);
  EXPECT_TRUE(same_shape(a.shape, b.shape));
  EXPECT_EQ(a.face_score, b.face_score);
  // A gate no window passes: every window turned away, no face (the skin start missed).
  vision::DetectorConfig cn = cg;
  cn.align_model = gate_at(1e30);
  vision::Detector d_none(cn);
  const vision::DetectionResult r = d_none.detect(io::view_of(img));
  EXPECT_EQ(r.search_gated, 72);
  EXPECT_FALSE(r.face_found);
  EXPECT_EQ(r.reason, vision::Reason::no_skin) << vision::to_string(r.reason);
  // ... unless the detector is told not to use the gates.
  cn.align_search_gate = false;
  vision::Detector d_off(cn);
  EXPECT_TRUE(d_off.detect(io::view_of(img)).face_found);
}

TEST(DefaultDetectorScan, TheShippedGatesTurnMostWindowsOfAFaceFreePhotoAway) {
  const cv::Mat photo =
      cv::imread(std::string(MEALASSIST_OPENCV_SAMPLES) + "/fruits.jpg", cv::IMREAD_COLOR);
  if (photo.empty()) GTEST_SKIP() << "OpenCV sample photos not installed (opencv-doc)";
  cv::Mat frame;
  cv::resize(photo, frame, cv::Size(640, 480), 0, 0, cv::INTER_AREA);
  vision::DetectorConfig c = vision::DetectorConfig::defaults();
  c.align_search_gate = true;
  vision::Detector d(c);
  const vision::DetectionResult r = d.detect(io::view_of(frame));
  EXPECT_FALSE(r.face_found);
  ASSERT_EQ(r.search_windows, 72) << "the scan should run on a face-free photo";
  EXPECT_GT(r.search_gated, 36) << "fewer than half the windows turned away";
}

TEST(DefaultDetectorScan, ValidateRejectsBadScanFieldsByName) {
  using vision::DetectorConfig;
  auto with = [](auto set) {
    DetectorConfig c = DetectorConfig::defaults();
    set(c);
    return validate_error(c);
  };
  for (int v : {-1, 7})
    EXPECT_TRUE(contains(with([&](DetectorConfig& c) { c.align_search_scales = v; }),
                         "align_search_scales"))
        << v;
  for (double v : {0.0, 0.04, 1.01, std::nan("")})
    EXPECT_TRUE(contains(with([&](DetectorConfig& c) { c.align_search_min_side = v; }),
                         "align_search_min_side"))
        << v;
  for (double v : {0.0, 0.09, 1.5, std::nan("")})
    EXPECT_TRUE(
        contains(with([&](DetectorConfig& c) { c.align_search_step = v; }), "align_search_step"))
        << v;
  for (int v : {0, -1, vision::kMaxSearchKeep + 1})
    EXPECT_TRUE(
        contains(with([&](DetectorConfig& c) { c.align_search_keep = v; }), "align_search_keep"))
        << v;
  EXPECT_EQ(with([](DetectorConfig& c) {
              c.align_search_scales = 0;  // off
              c.align_search_min_side = 1.0;
              c.align_search_step = 0.1;
              c.align_search_keep = vision::kMaxSearchKeep;
            }),
            "");
}

TEST(DefaultDetectorConfig, ValidateRejectsBadLearnedAlignmentFieldsByName) {
  using vision::DetectorConfig;
  EXPECT_EQ(validate_error(DetectorConfig::defaults()), "");
  for (int rule : {0, 1, 2, 3}) {
    DetectorConfig c = DetectorConfig::defaults();
    c.align_open_rule = rule;
    EXPECT_EQ(validate_error(c), "") << rule;
  }
  for (int rule : {4, -1}) {
    DetectorConfig c = DetectorConfig::defaults();
    c.align_open_rule = rule;
    EXPECT_TRUE(contains(validate_error(c), "align_open_rule"))
        << rule << ": " << validate_error(c);
  }
  for (double gap : {1.5, 1.0, -0.1, std::nan("")}) {
    DetectorConfig c = DetectorConfig::defaults();
    c.align_open_gap = gap;
    EXPECT_TRUE(contains(validate_error(c), "align_open_gap")) << gap << ": " << validate_error(c);
  }
  {
    DetectorConfig c = DetectorConfig::defaults();
    c.align_open_gap = 0.2;
    EXPECT_EQ(validate_error(c), "");
  }
  const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();
  for (double bad : {nan, inf, -inf}) {
    DetectorConfig c = DetectorConfig::defaults();
    c.align_face_margin = bad;
    EXPECT_TRUE(contains(validate_error(c), "margin")) << bad << ": " << validate_error(c);
    c = DetectorConfig::defaults();
    c.align_open_margin = bad;
    EXPECT_TRUE(contains(validate_error(c), "margin")) << bad << ": " << validate_error(c);
  }
  {
    DetectorConfig c = DetectorConfig::defaults();
    c.align_face_margin = -0.5;  // finite margins of either sign are allowed
    c.align_open_margin = 0.5;
    EXPECT_EQ(validate_error(c), "");
  }
  // A Detector refuses a bad configuration too.
  DetectorConfig c = DetectorConfig::defaults();
  c.align_open_rule = 4;
  EXPECT_THROW(vision::Detector d(c), ConfigError);
}

TEST(DefaultDetector, TheConfiguredAlignModelIsTheOneUsed) {
  const auto f = drawn(1.0);
  // The built-in model passed explicitly: the same result as the default (null = built-in).
  vision::DetectorConfig same = vision::DetectorConfig::defaults();
  same.align_model = std::make_shared<const AlignModel>(AlignModel::builtin());
  vision::Detector d_same(same);
  const vision::DetectionResult a = d_same.detect(io::view_of(f.bgr));
  const vision::DetectionResult b = run_default(f.bgr);
  ASSERT_TRUE(a.face_found) << vision::to_string(a.reason);
  EXPECT_EQ(a.reason, b.reason);
  EXPECT_TRUE(same_shape(a.shape, b.shape));
  EXPECT_EQ(a.face_score, b.face_score);
  // The same model with a face threshold no window reaches: no face on the drawn face.
  auto strict = std::make_shared<AlignModel>(AlignModel::builtin());
  strict->face_threshold = 1e9;
  vision::DetectorConfig c = vision::DetectorConfig::defaults();
  c.align_model = strict;
  vision::Detector d(c);
  const vision::DetectionResult r = d.detect(io::view_of(f.bgr));
  EXPECT_FALSE(r.face_found);
  EXPECT_FALSE(r.shape_found);
  EXPECT_FALSE(r.mouth_found);
  EXPECT_EQ(r.reason, vision::Reason::no_face) << vision::to_string(r.reason);
  EXPECT_TRUE(std::isfinite(r.face_score));  // it was scored, and refused
  // (after every retry start: the best of them scores no lower than the first start did)
  EXPECT_GE(r.face_score, b.face_score);
  // An opening regressor that reads every mouth shut (all weights 0, bias -1): found, but
  // closed, with an opening of 0.
  auto shut = std::make_shared<AlignModel>(AlignModel::builtin());
  ASSERT_TRUE(shut->has_opening());
  std::fill(shut->opening.w.edit().begin(), shut->opening.w.edit().end(), 0.0f);
  shut->opening.w.edit().back() = -1.0f;
  c.align_model = shut;
  vision::Detector d2(c);
  const vision::DetectionResult r2 = d2.detect(io::view_of(f.bgr));
  EXPECT_TRUE(r2.mouth_found);
  EXPECT_FALSE(r2.mouth_open);
  EXPECT_EQ(r2.opening, 0.0);
  EXPECT_EQ(r2.reason, vision::Reason::mouth_closed) << vision::to_string(r2.reason);
  // With the open score deciding (align_open_gap = 0): an open threshold no mouth reaches.
  auto high = std::make_shared<AlignModel>(AlignModel::builtin());
  high->open_threshold = 1e9;
  c.align_model = high;
  c.align_open_gap = 0.0;
  vision::Detector d3(c);
  const vision::DetectionResult r3 = d3.detect(io::view_of(f.bgr));
  EXPECT_TRUE(r3.mouth_found);
  EXPECT_FALSE(r3.mouth_open);
  EXPECT_EQ(r3.reason, vision::Reason::mouth_closed) << vision::to_string(r3.reason);
}

// Safety: points the model puts outside the frame are never reported as a mouth to feed.
TEST(DefaultDetector, PointsOutsideTheFrameAreNotReportedAsAMouth) {
  const auto f = drawn(1.0);
  // The built-in model with its last stage's bias moving every point down by 2 window sides
  // (about 400 px on the 200 px face): nostrils and mouth land below the 480-row frame.
  auto shifted = std::make_shared<AlignModel>(AlignModel::builtin());
  LinearMap& last = shifted->stages.back();
  for (int k = 0; k < 68; ++k)
    last.w.edit()[static_cast<std::size_t>(last.rows - 1) * 136 +
                  static_cast<std::size_t>(2 * k + 1)] += 2.0f;
  vision::DetectorConfig c = vision::DetectorConfig::defaults();
  c.align_model = shifted;
  c.align_face_margin = -1e6;  // let the face score pass: the check under test comes after it
  vision::Detector d(c);
  const vision::DetectionResult r = d.detect(io::view_of(f.bgr));
  EXPECT_FALSE(r.mouth_found);
  EXPECT_FALSE(r.mouth_open);
  EXPECT_NE(r.reason, vision::Reason::ok) << vision::to_string(r.reason);
  EXPECT_FALSE(r.nostrils_found);
  // Moved by 100 window sides (beyond twice the frame): not even a face.
  auto far = std::make_shared<AlignModel>(AlignModel::builtin());
  LinearMap& lf = far->stages.back();
  for (int k = 0; k < 68; ++k)
    lf.w.edit()[static_cast<std::size_t>(lf.rows - 1) * 136 + static_cast<std::size_t>(2 * k)] +=
        100.0f;
  c.align_model = far;
  vision::Detector d2(c);
  const vision::DetectionResult r2 = d2.detect(io::view_of(f.bgr));
  EXPECT_FALSE(r2.face_found);
  EXPECT_EQ(r2.reason, vision::Reason::no_face) << vision::to_string(r2.reason);
}

// ---- the pixel convention at the Detector's boundary ---------------------------------------
// The alignment works in its own frame (pixel centres at +0.5, align.hpp); DetectionResult and
// FaceTrack are in geometry.hpp's (centres at the pixel indices, as in OpenCV).

// The Detector's points are the alignment's own, run by hand from the same start, moved by
// exactly -0.5 px in x and y; so are the points derived from them.
TEST(PixelConvention, TheDetectorReportsTheAlignmentsPointsHalfAPixelUpAndLeft) {
  const auto f = drawn(1.0);
  const vision::DetectionResult r = run_default(f.bgr);
  ASSERT_TRUE(r.shape_found) << vision::to_string(r.reason);
  ASSERT_TRUE(r.mouth_found);
  const AlignModel& m = AlignModel::builtin();
  AlignScratch s;
  s.reserve(m);
  Shape68 own;
  ASSERT_TRUE(vision::align(io::view_of(f.bgr), m, m.initial_window(r.coarse_face), s, own, true));
  double score = vision::face_score(io::view_of(f.bgr), m, own, s);
  vision::refine_alignment(io::view_of(f.bgr), m,
                           vision::DetectorConfig::defaults().align_refine_passes, s, own, score);
  EXPECT_EQ(r.face_score, score);
  ASSERT_TRUE(vision::lip_fit(io::view_of(f.bgr), m, s, own));  // the mouth's own trees
  for (std::size_t k = 0; k < own.size(); ++k) {
    EXPECT_EQ(r.shape[k].x, own[k].x - 0.5) << k;
    EXPECT_EQ(r.shape[k].y, own[k].y - 0.5) << k;
  }
  const vision::ShapePoints d = vision::derive(own);
  auto expect_moved = [](const PointF& reported, const PointF& own_point, const char* what) {
    EXPECT_EQ(reported.x, own_point.x - 0.5) << what;
    EXPECT_EQ(reported.y, own_point.y - 0.5) << what;
  };
  expect_moved(r.nostril_left, d.nostril_left, "nostril_left");
  expect_moved(r.nostril_right, d.nostril_right, "nostril_right");
  expect_moved(r.nostril_centre, d.nostril_mid, "nostril_centre");
  expect_moved(r.mouth_centre, d.mouth, "mouth_centre");
  expect_moved(r.eye_left, d.eye_left, "eye_left");
  expect_moved(r.eye_right, d.eye_right, "eye_right");
}

// A model whose stages move no point (no trees, no lip trees) and whose face score always passes:
// the Detector's points are its mean shape placed on the start window.
std::shared_ptr<const AlignModel> still_model() {
  auto m = std::make_shared<AlignModel>(AlignModel::builtin());
  for (LinearMap& st : m->stages) std::fill(st.w.edit().begin(), st.w.edit().end(), 0.0f);
  m->ert.clear();
  m->lips.clear();
  m->scan_gate.clear();
  m->scan_gate_threshold.clear();
  std::fill(m->face.w.edit().begin(), m->face.w.edit().end(), 0.0f);
  m->face.w.edit().back() = 1.0f;  // the bias: every window scores 1
  m->face_threshold = 0.0;
  m->init_dx = m->init_dy = 0.0;
  m->init_side = 1.0;
  PointF c{};  // the mean shape about its own centroid
  for (const PointF& p : m->mean_shape) c.x += p.x / 68, c.y += p.y / 68;
  for (PointF& p : m->mean_shape) p = {p.x - c.x, p.y - c.y};
  m->check();
  return m;
}

vision::DetectorConfig with_still_model() {
  vision::DetectorConfig c = vision::DetectorConfig::defaults();
  c.align_model = still_model();
  c.align_face_margin = 0.0;
  return c;
}

// Against OpenCV's convention: the start window sits on the centre of the coarse rectangle's
// pixels, the mean of their indices (x + (width - 1) / 2), so the still model's points have
// their centroid there; a +0.5 frame left in would put it at x + width / 2.
TEST(PixelConvention, TheStartOnTheCoarseRectangleIsCentredOnItsPixelsMeanIndex) {
  const auto f = drawn(1.0);
  vision::Detector d(with_still_model());
  const vision::DetectionResult r = d.detect(io::view_of(f.bgr));
  ASSERT_TRUE(r.shape_found) << vision::to_string(r.reason);
  ASSERT_FALSE(r.coarse_face.empty());
  PointF c{};
  for (const PointF& p : r.shape) c.x += p.x / 68, c.y += p.y / 68;
  EXPECT_NEAR(c.x, r.coarse_face.x + (r.coarse_face.width - 1) / 2.0, 1e-9);
  EXPECT_NEAR(c.y, r.coarse_face.y + (r.coarse_face.height - 1) / 2.0, 1e-9);
}

// A tracked face goes back in through FaceTrack in the image frame: with a model that moves no
// point, frame after frame the points stay where they were (a frame mismatch between the way
// out and the way in would move them by half a pixel a frame).
TEST(PixelConvention, TrackedPointsComeBackWhereTheyWereReported) {
  const auto f = drawn(1.0);
  vision::Detector d(with_still_model());
  vision::FaceTrack track;
  vision::DetectionResult r;
  d.detect(io::view_of(f.bgr), track, r);
  ASSERT_TRUE(r.shape_found) << vision::to_string(r.reason);
  const Shape68 first = r.shape;
  for (int frame = 1; frame <= 5; ++frame) {
    track = vision::next_track(r, track);
    d.detect(io::view_of(f.bgr), track, r);
    ASSERT_TRUE(r.tracked) << "frame " << frame;
    for (std::size_t k = 0; k < first.size(); ++k) {
      EXPECT_NEAR(r.shape[k].x, first[k].x, 1e-9) << "frame " << frame << " point " << k;
      EXPECT_NEAR(r.shape[k].y, first[k].y, 1e-9) << "frame " << frame << " point " << k;
    }
  }
}

TEST(DefaultDetector, AnInconsistentModelIsRefusedWhenTheDetectorIsBuilt) {
  auto broken = std::make_shared<AlignModel>(AlignModel::builtin());
  broken->stages[0].rows = 5;  // no longer the descriptor length + 1
  vision::DetectorConfig c = vision::DetectorConfig::defaults();
  c.align_model = broken;
  try {
    vision::Detector d(c);
    FAIL() << "an inconsistent model was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("stage 1"), std::string::npos) << e.what();
  }
  auto open_bad = std::make_shared<AlignModel>(AlignModel::builtin());
  open_bad->open.w.edit().pop_back();
  c.align_model = open_bad;
  EXPECT_THROW(vision::Detector d(c), ConfigError);
}

// ---- refinement (DetectorConfig::align_refine_passes) ---------------------------------------
// A pass is kept only when it raises the face score: from a score nothing beats no pass is
// kept and the points stay; from no score yet (NaN) the first pass is kept.
bool same(const Shape68& a, const Shape68& b) {
  for (std::size_t k = 0; k < a.size(); ++k)
    if (a[k].x != b[k].x || a[k].y != b[k].y) return false;
  return true;
}

TEST(Refine, APassIsKeptOnlyWhenTheFaceScoreRises) {
  const auto f = drawn(0.5);
  const AlignModel& m = AlignModel::builtin();
  const vision::RgbView v = io::view_of(f.bgr);
  AlignScratch s;
  s.reserve(m);
  Shape68 start;
  const vision::RectI coarse = run_default(f.bgr).coarse_face;
  ASSERT_TRUE(vision::align(v, m, m.initial_window(coarse), s, start, true));
  Shape68 a = start;
  double top = std::numeric_limits<double>::infinity();
  EXPECT_EQ(vision::refine_alignment(v, m, 3, s, a, top), 0);
  EXPECT_TRUE(same(a, start));
  Shape68 b = start;
  double none = std::nan("");
  EXPECT_GE(vision::refine_alignment(v, m, 1, s, b, none), 1);
  EXPECT_TRUE(std::isfinite(none));
  EXPECT_FALSE(same(b, start));
  Shape68 c = start;
  double score = vision::face_score(v, m, c, s);
  const double before = score;
  const int kept = vision::refine_alignment(v, m, 2, s, c, score);
  EXPECT_GE(score, before);
  EXPECT_EQ(kept == 0, same(c, start));
  EXPECT_EQ(vision::refine_alignment(v, m, 0, s, c, score), 0);
}

// The preset's refinement never lowers the face score a fresh search ends with.
TEST(Refine, TheDefaultPresetsFaceScoreIsAtLeastTheUnrefinedOne) {
  vision::DetectorConfig off = vision::DetectorConfig::defaults();
  ASSERT_EQ(off.align_refine_passes, 1);
  off.align_refine_passes = 0;
  for (const double opening : {0.0, 0.5, 1.0}) {
    const auto f = drawn(opening);
    vision::Detector a(vision::DetectorConfig::defaults()), b(off);
    const vision::DetectionResult ra = a.detect(io::view_of(f.bgr));
    const vision::DetectionResult rb = b.detect(io::view_of(f.bgr));
    ASSERT_TRUE(ra.shape_found && rb.shape_found) << opening;
    EXPECT_GE(ra.face_score, rb.face_score) << opening;
  }
}

}  // namespace
