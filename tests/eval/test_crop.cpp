// Webcam-like crops: 4:3, the face a third of the width, 640x480, and points that move with
// the pixels (checked by drawing a dot and finding it again in the rendered crop).
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <random>

#include "mealassist/common/error.hpp"
#include "mealassist/eval/crop.hpp"

using namespace mealassist::eval;

TEST(CropWindow, IsFourByThreeWithTheFaceAThirdOfItsWidth) {
  const CropConfig cfg;
  const CropTransform t = crop_window(cv::Rect2f(400, 300, 200, 220), cv::Size(1600, 1200), cfg);
  EXPECT_EQ(t.window.width % 4, 0);
  EXPECT_EQ(t.window.width * 3, t.window.height * 4);
  EXPECT_NEAR(t.window.width, 600, 4);
  EXPECT_NEAR(t.window.x + t.window.width / 2.0, 500, 1);
  EXPECT_NEAR(t.window.y + t.window.height / 2.0, 410, 1);
  EXPECT_DOUBLE_EQ(t.scale, 640.0 / t.window.width);
  EXPECT_DOUBLE_EQ(t.outside_frac, 0.0);
  const cv::Rect2f face = t.apply(cv::Rect2f(400, 300, 200, 220));
  EXPECT_NEAR(face.width / 640.0, 1.0 / 3.0, 0.01);
}

TEST(CropWindow, UsesTheHeightForTallNarrowFacesAndHonoursTheScale) {
  CropConfig cfg;
  cfg.window_scale = 4.0;
  // A profile-like box 60 wide, 200 high: face width taken as 0.75 * 200 = 150.
  const CropTransform t = crop_window(cv::Rect2f(0, 0, 60, 200), cv::Size(100, 100), cfg);
  EXPECT_NEAR(t.window.width, 600, 4);
  EXPECT_GT(t.outside_frac, 0.5);
}

TEST(CropWindow, RejectsBadConfigs) {
  CropConfig cfg;
  cfg.window_scale = 0;
  EXPECT_THROW(crop_window(cv::Rect2f(0, 0, 10, 10), cv::Size(100, 100), cfg),
               mealassist::ConfigError);
  cfg.window_scale = 3;
  cfg.out_height = 500;
  EXPECT_THROW(crop_window(cv::Rect2f(0, 0, 10, 10), cv::Size(100, 100), cfg),
               mealassist::ConfigError);
}

TEST(CropTransform, ApplyAndInvertAreInverse) {
  const CropTransform t = crop_window(cv::Rect2f(37, 41, 83, 90), cv::Size(300, 300), CropConfig{});
  for (const cv::Point2f p : {cv::Point2f(0, 0), cv::Point2f(55.25f, 71.5f), cv::Point2f(299, 3)}) {
    const cv::Point2f q = t.invert(t.apply(p));
    EXPECT_NEAR(q.x, p.x, 1e-3);
    EXPECT_NEAR(q.y, p.y, 1e-3);
  }
}

// Property: a bright 3x3 dot drawn at a random pixel of a random photo size shows up in the
// 640x480 crop at transform.apply(dot) (within a crop pixel, plus half a source pixel scaled),
// for shrinking and enlarging windows, inside and partly outside the photo. Seeded.
TEST(RenderCrop, PointsMoveWithThePixels) {
  std::mt19937 rng(20240601u);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 40; ++trial) {
    const int w = 200 + static_cast<int>(u(rng) * 1800), h = 200 + static_cast<int>(u(rng) * 1400);
    const float face_w = static_cast<float>(30 + u(rng) * 0.5 * std::min(w, h));
    const cv::Rect2f face(static_cast<float>(u(rng) * (double(w) - face_w)),
                          static_cast<float>(u(rng) * (double(h) - face_w)), face_w, face_w * 1.1f);
    const CropConfig cfg;
    const CropTransform t = crop_window(face, cv::Size(w, h), cfg);
    cv::Mat img(h, w, CV_8UC3, cv::Scalar(20, 20, 20));
    const cv::Point dot(static_cast<int>(face.x + face.width * u(rng)),
                        static_cast<int>(face.y + face.height * u(rng)));
    if (dot.x < 1 || dot.y < 1 || dot.x >= w - 1 || dot.y >= h - 1) continue;
    cv::rectangle(img, cv::Rect(dot.x - 1, dot.y - 1, 3, 3), cv::Scalar(255, 255, 255), cv::FILLED);
    const cv::Mat crop = render_crop(img, t, cfg);
    ASSERT_EQ(crop.size(), cv::Size(640, 480));
    cv::Mat gray;
    cv::cvtColor(crop, gray, cv::COLOR_BGR2GRAY);
    const cv::Moments m = cv::moments(gray > 60, true);
    ASSERT_GT(m.m00, 0) << "trial " << trial;
    const cv::Point2f found(static_cast<float>(m.m10 / m.m00), static_cast<float>(m.m01 / m.m00));
    const cv::Point2f expect = t.apply(cv::Point2f(dot));
    const double tol = 1.0 + 0.5 * t.scale;
    EXPECT_NEAR(found.x, expect.x, tol) << "trial " << trial << " scale " << t.scale;
    EXPECT_NEAR(found.y, expect.y, tol) << "trial " << trial << " scale " << t.scale;
  }
}

TEST(RenderCrop, PadsOutsideThePhotoByReplicateOrBlack) {
  cv::Mat img(100, 100, CV_8UC3, cv::Scalar(10, 200, 30));
  CropConfig cfg;
  const CropTransform t =
      crop_window(cv::Rect2f(0, 0, 40, 40), img.size(), cfg);  // reaches left/top out
  ASSERT_GT(t.outside_frac, 0.0);
  const cv::Mat rep = render_crop(img, t, cfg);
  EXPECT_EQ(rep.at<cv::Vec3b>(0, 0), cv::Vec3b(10, 200, 30));
  cfg.pad_black = true;
  const cv::Mat blk = render_crop(img, t, cfg);
  EXPECT_EQ(blk.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 0));
  EXPECT_EQ(blk.at<cv::Vec3b>(479, 639), cv::Vec3b(10, 200, 30));
}

TEST(FaceFreeViews, GiveTheWholePhotoAndFourQuartersAllFourByThree) {
  const auto v = face_free_views(cv::Size(1000, 600), CropConfig{});
  ASSERT_EQ(v.size(), 5u);
  EXPECT_EQ(v[0].window.width, 800);  // 600 high -> 800 wide
  EXPECT_DOUBLE_EQ(v[0].outside_frac, 0.0);
  for (const auto& t : v) {
    EXPECT_EQ(t.window.width * 3, t.window.height * 4);
    EXPECT_DOUBLE_EQ(t.outside_frac, 0.0);
  }
  EXPECT_LT(v[1].window.x + v[1].window.width / 2, 500);
  EXPECT_GT(v[4].window.y + v[4].window.height / 2, 300);
}

TEST(IsGrayscale, TellsGreyPhotosFromColourOnes) {
  cv::Mat grey(50, 50, CV_8UC3);
  cv::randu(grey, 0, 255);
  cv::Mat g1;
  cv::cvtColor(grey, g1, cv::COLOR_BGR2GRAY);
  cv::Mat g3;
  cv::cvtColor(g1, g3, cv::COLOR_GRAY2BGR);
  EXPECT_TRUE(is_grayscale(g1));
  EXPECT_TRUE(is_grayscale(g3));
  EXPECT_FALSE(is_grayscale(grey));
  EXPECT_FALSE(is_grayscale(cv::Mat(50, 50, CV_8UC3, cv::Scalar(90, 120, 170))));  // skin tone
}
