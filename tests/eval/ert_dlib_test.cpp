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
