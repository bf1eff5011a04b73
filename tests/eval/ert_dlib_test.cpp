// The tree cascade's inference (vision::ert_fit) against dlib's own shape_predictor: dlib's
// 68-point model, converted with ert_from_dlib, must give dlib's points from the same
// rectangle on the same grey image.
#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "mealassist/common/error.hpp"
#include "mealassist/eval/train.hpp"
#include "mealassist/vision/align.hpp"

namespace fs = std::filesystem;
using namespace mealassist;

namespace {

const dlib::shape_predictor& dlib_model() {
  static dlib::shape_predictor sp = [] {
    dlib::shape_predictor p;
    dlib::deserialize(MEALASSIST_DLIB_SHAPE_MODEL) >> p;
    return p;
  }();
  return sp;
}

}  // namespace

TEST(ErtFromDlib, SameInferenceAsDlibOnARealFace) {
  if (!fs::exists(MEALASSIST_DLIB_SHAPE_MODEL))
    GTEST_SKIP() << "missing " << MEALASSIST_DLIB_SHAPE_MODEL;
  const fs::path photo = fs::path(MEALASSIST_OPENCV_SAMPLES) / "messi5.jpg";
  if (!fs::exists(photo)) GTEST_SKIP() << "missing " << photo;
  const cv::Mat small = cv::imread(photo.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(small.empty());
  cv::Mat bgr;  // twice the size: the face is large enough for dlib's detector
  cv::resize(small, bgr, cv::Size(), 2.0, 2.0, cv::INTER_LINEAR);
  vision::AlignModel m;
  eval::ert_from_dlib(dlib_model(), m);
  ASSERT_EQ(m.ert.size(), 15u);  // dlib's model: 15 levels of 500 trees of depth 4
  EXPECT_EQ(m.ert[0].trees(), 500u);
  EXPECT_EQ(m.ert[0].depth, 4);
  dlib::array2d<unsigned char> grey(bgr.rows, bgr.cols);
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
      grey[y][x] = vision::ert_grey(p[2], p[1], p[0]);
    }
  vision::AlignScratch s;
  s.reserve(m);
  const vision::RgbView view{bgr.data, bgr.cols, bgr.rows, bgr.step[0], vision::ChannelOrder::bgr};
  // The face dlib's detector finds, and that square moved and scaled (starts the trees must
  // still follow).
  auto faces = dlib::get_frontal_face_detector()(grey);
  ASSERT_FALSE(faces.empty());
  const dlib::rectangle f = faces[0];
  const long w = f.width();
  for (const dlib::rectangle r :
       {f,
        dlib::rectangle(f.left() - w / 8, f.top() + w / 10, f.right() + w / 8,
                        f.bottom() + w / 10 + w / 4),
        dlib::rectangle(f.left() + w / 10, f.top() - w / 12, f.right() - w / 10,
                        f.bottom() - w / 12 - w / 5)}) {
    const dlib::full_object_detection d = dlib_model()(grey, r);
    vision::Shape68 ours;
    ASSERT_TRUE(vision::ert_fit(view, m, static_cast<double>(r.left()),
                                static_cast<double>(r.top()), static_cast<double>(r.right()),
                                static_cast<double>(r.bottom()), s, ours));
    // dlib rounds its points to whole pixels; ours are at pixel centres + 0.5; our leaves are
    // int16 (steps of 1/32767 of a level's largest), so a feature pixel can round the other way
    // now and then: the same points within about a pixel, not bit for bit.
    double sum = 0, worst = 0;
    for (std::size_t k = 0; k < 68; ++k) {
      const double dx =
          ours[k].x - 0.5 - static_cast<double>(d.part(static_cast<unsigned long>(k)).x());
      const double dy =
          ours[k].y - 0.5 - static_cast<double>(d.part(static_cast<unsigned long>(k)).y());
      sum += std::hypot(dx, dy);
      worst = std::max(worst, std::hypot(dx, dy));
    }
    EXPECT_LT(sum / 68, 0.6) << "rectangle " << r << " (face " << r.width() << " px)";
    EXPECT_LT(worst, 1.5) << "rectangle " << r;
  }
}

TEST(ErtFromDlib, ModelsThatAreNotSixtyEightPointsAreRefused) {
  // A 5-point predictor (dlib's other landmark model shape) with one tree of one split.
  dlib::matrix<float, 0, 1> init(10);
  init = 0.5f;
  for (long k = 0; k < 10; k += 2) init(k) = 0.1f * static_cast<float>(k);
  dlib::impl::regression_tree tree;
  tree.splits = {dlib::impl::split_feature{0, 1, 0.0f}};
  dlib::matrix<float, 0, 1> leaf(10);
  leaf = 0.0f;
  tree.leaf_values = {leaf, leaf};
  const std::vector<std::vector<dlib::impl::regression_tree>> forests = {{tree}};
  const std::vector<std::vector<dlib::vector<float, 2>>> pixels = {{{0.2f, 0.2f}, {0.6f, 0.6f}}};
  const dlib::shape_predictor five(init, forests, pixels);
  vision::AlignModel m;
  try {
    eval::ert_from_dlib(five, m);
    FAIL() << "converted a 5-point model";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("68-point"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(m.ert.empty());
}

// The lip trees (vision::lip_fit) against dlib on a 20-point predictor: random trees (three
// levels of 40 trees of depth 3 on pixels around the mouth) on a real photo; lip_fit's window
// of a mouth whose square has whole-pixel corners is the rectangle dlib is given.
TEST(ErtFromDlib, LipTreesGiveDlibsPointsFromTheLipWindow) {
  const fs::path photo = fs::path(MEALASSIST_OPENCV_SAMPLES) / "messi5.jpg";
  if (!fs::exists(photo)) GTEST_SKIP() << "missing " << photo;
  const cv::Mat bgr = cv::imread(photo.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(bgr.empty());
  constexpr long N = vision::kLipPoints;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f), leaf(-0.02f, 0.02f);
  dlib::matrix<float, 0, 1> init(2 * N);
  for (long k = 0; k < N; ++k) {  // an ellipse of lips in the unit square
    const double a = 2 * M_PI * static_cast<double>(k % 12) / 12;
    const double r = k < 12 ? 0.3 : 0.18;
    init(2 * k) = static_cast<float>(0.5 + r * std::cos(a));
    init(2 * k + 1) = static_cast<float>(0.5 + 0.4 * r * std::sin(a));
  }
  std::vector<std::vector<dlib::impl::regression_tree>> forests(3);
  std::vector<std::vector<dlib::vector<float, 2>>> pixels(3);
  for (std::size_t l = 0; l < forests.size(); ++l) {
    for (int i = 0; i < 60; ++i)
      pixels[l].push_back({0.1f + 0.8f * unit(rng), 0.2f + 0.6f * unit(rng)});
    for (int t = 0; t < 40; ++t) {
      dlib::impl::regression_tree tree;
      for (int s = 0; s < 7; ++s)
        tree.splits.push_back({static_cast<unsigned long>(rng() % 60),
                               static_cast<unsigned long>(rng() % 60), 60.0f * unit(rng) - 30.0f});
      for (int v = 0; v < 8; ++v) {
        dlib::matrix<float, 0, 1> values(2 * N);
        for (long k = 0; k < 2 * N; ++k) values(k) = leaf(rng);
        tree.leaf_values.push_back(values);
      }
      forests[l].push_back(tree);
    }
  }
  const dlib::shape_predictor sp(init, forests, pixels);
  vision::AlignModel m;
  eval::lips_from_dlib(sp, m);
  ASSERT_EQ(m.lips.size(), 3u);
  ASSERT_TRUE(m.has_lips());
  // A mouth centred at (200.5, 250.5) (the alignment's frame), corners 40 px apart: the lip
  // window's square runs from pixel index 168 to 232 (side 1.6 x 40).
  vision::Shape68 shape{};
  for (std::size_t k = 0; k < 48; ++k) shape[k] = {200.5, 150.5};
  for (int j = 0; j < 12; ++j) {  // outer lips from the left corner (48) round to the right (54)
    const double a = M_PI + 2 * M_PI * j / 12;
    shape[static_cast<std::size_t>(48 + j)] = {200.5 + 20 * std::cos(a), 250.5 + 8 * std::sin(a)};
  }
  for (int j = 0; j < 8; ++j) {  // inner lips
    const double a = M_PI + 2 * M_PI * j / 8;
    shape[static_cast<std::size_t>(60 + j)] = {200.5 + 12 * std::cos(a), 250.5 + 3 * std::sin(a)};
  }
  const vision::Window w = vision::lip_window(m, shape);
  ASSERT_NEAR(w.cx, 200.5, 1e-9);
  ASSERT_NEAR(w.cy, 250.5, 1e-9);
  ASSERT_NEAR(w.side, 64.0, 1e-9);
  dlib::array2d<unsigned char> grey(bgr.rows, bgr.cols);
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
      grey[y][x] = vision::ert_grey(p[2], p[1], p[0]);
    }
  const dlib::full_object_detection d = sp(grey, dlib::rectangle(168, 218, 232, 282));
  vision::AlignScratch s;
  s.reserve(m);
  const vision::RgbView view{bgr.data, bgr.cols, bgr.rows, bgr.step[0], vision::ChannelOrder::bgr};
  vision::Shape68 ours = shape;
  ASSERT_TRUE(vision::lip_fit(view, m, s, ours));
  double sum = 0, moved = 0;
  for (long k = 0; k < N; ++k) {
    const vision::PointF& p = ours[static_cast<std::size_t>(48 + k)];
    sum += std::hypot(p.x - 0.5 - static_cast<double>(d.part(static_cast<unsigned long>(k)).x()),
                      p.y - 0.5 - static_cast<double>(d.part(static_cast<unsigned long>(k)).y()));
    moved += std::hypot(p.x - shape[static_cast<std::size_t>(48 + k)].x,
                        p.y - shape[static_cast<std::size_t>(48 + k)].y);
  }
  EXPECT_LT(sum / N, 0.6);    // dlib rounds to whole pixels
  EXPECT_GT(moved / N, 1.0);  // the lips are the trees' own, not the given ones
  for (std::size_t k = 0; k < 48; ++k) EXPECT_EQ(ours[k].x, shape[k].x) << k;
  // A 68-point predictor is not a lip model, and a failed conversion keeps the lips there were.
  if (fs::exists(MEALASSIST_DLIB_SHAPE_MODEL)) {
    EXPECT_THROW(eval::lips_from_dlib(dlib_model(), m), ConfigError);
    EXPECT_EQ(m.lips.size(), 3u);
  }
}
