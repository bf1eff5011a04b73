// The spoon and arm drawn across a face (eval/spoon.hpp): where it draws, that it is the same
// for the same seed, and that a face it cannot place is left untouched.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/core.hpp>

#include "mealassist/eval/spoon.hpp"

namespace {

using namespace mealassist::eval;

// An upright face on a 640 x 480 grey frame: eyes at y 200, mouth corners 60 px apart at y 300.
SpoonFace upright_face() {
  SpoonFace f;
  f.eyes_centre = {320, 200};
  f.mouth_left = {290, 300};
  f.mouth_right = {350, 300};
  f.mouth_centre = {320, 302};
  return f;
}

cv::Mat grey_frame() { return cv::Mat(480, 640, CV_8UC3, cv::Scalar(128, 128, 128)); }

// How many pixels of `a` differ from `b` within `r`.
int changed(const cv::Mat& a, const cv::Mat& b, const cv::Rect& r) {
  cv::Mat d;
  cv::absdiff(a(r), b(r), d);
  cv::Mat grey;
  cv::transform(d, grey, cv::Matx13f(1, 1, 1));
  return cv::countNonZero(grey > 0);
}

TEST(DrawSpoon, DrawsUnderTheMouthAndLeavesTheEyesAndUpperLipAlone) {
  const cv::Mat clean = grey_frame();
  int near_mouth = 0;
  for (unsigned seed = 1; seed <= 50; ++seed) {
    cv::Mat img = clean.clone();
    std::mt19937 rng(seed);
    ASSERT_TRUE(draw_spoon(img, upright_face(), rng)) << seed;
    EXPECT_GT(changed(img, clean, {0, 0, 640, 480}), 500) << seed;  // something of size
    // The eyes' band and the upper lip (above the mouth's centre line) stay as they were.
    EXPECT_EQ(changed(img, clean, {260, 180, 120, 40}), 0) << seed;
    EXPECT_EQ(changed(img, clean, {295, 285, 50, 12}), 0) << seed;
    // The bowl: within a mouth width under the mouth.
    if (changed(img, clean, {290, 310, 60, 50}) > 0) ++near_mouth;
  }
  EXPECT_EQ(near_mouth, 50);
}

TEST(DrawSpoon, TheSameSeedDrawsTheSameSpoonAndAnotherSeedAnother) {
  cv::Mat a = grey_frame(), b = grey_frame(), c = grey_frame();
  std::mt19937 ra(spoon_seed("face_1")), rb(spoon_seed("face_1")), rc(spoon_seed("face_2"));
  ASSERT_TRUE(draw_spoon(a, upright_face(), ra));
  ASSERT_TRUE(draw_spoon(b, upright_face(), rb));
  ASSERT_TRUE(draw_spoon(c, upright_face(), rc));
  EXPECT_EQ(changed(a, b, {0, 0, 640, 480}), 0);
  EXPECT_GT(changed(a, c, {0, 0, 640, 480}), 0);
}

TEST(DrawSpoon, AFaceItCannotPlaceOrAWrongImageIsLeftUntouched) {
  const cv::Mat clean = grey_frame();
  std::mt19937 rng(3);
  SpoonFace tiny = upright_face();
  tiny.mouth_right = {292, 300};  // a 2 px mouth
  SpoonFace nan_face = upright_face();
  nan_face.mouth_centre.x = std::numeric_limits<float>::quiet_NaN();
  SpoonFace no_height = upright_face();
  no_height.eyes_centre = no_height.mouth_centre;  // no eyes-to-mouth direction
  for (const SpoonFace& f : {tiny, nan_face, no_height}) {
    cv::Mat img = clean.clone();
    EXPECT_FALSE(draw_spoon(img, f, rng));
    EXPECT_EQ(changed(img, clean, {0, 0, 640, 480}), 0);
  }
  cv::Mat grey1(480, 640, CV_8UC1, cv::Scalar(128));
  EXPECT_FALSE(draw_spoon(grey1, upright_face(), rng));
  cv::Mat empty;
  EXPECT_FALSE(draw_spoon(empty, upright_face(), rng));
}

TEST(SpoonFace, TakesTheCornersTheLipsMeanAndTheEyesMean) {
  std::array<cv::Point2f, 68> p{};
  for (int k = 0; k < 68; ++k) p[static_cast<std::size_t>(k)] = {static_cast<float>(k), 0.0f};
  const SpoonFace f = spoon_face(p);
  EXPECT_FLOAT_EQ(f.mouth_left.x, 48.0f);
  EXPECT_FLOAT_EQ(f.mouth_right.x, 54.0f);
  EXPECT_FLOAT_EQ(f.mouth_centre.x, 57.5f);  // mean of 48..67
  EXPECT_FLOAT_EQ(f.eyes_centre.x, 41.5f);   // mean of 36..47
}

TEST(SpoonSeed, IsFnv1aOfTheName) {
  EXPECT_EQ(spoon_seed(""), 2166136261u);
  EXPECT_EQ(spoon_seed("a"), 0xe40c292cu);  // the published FNV-1a 32-bit test vector
  EXPECT_NE(spoon_seed("2201910996_1"), spoon_seed("2201910996_2"));
}

}  // namespace
