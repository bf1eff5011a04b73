// Calibration and triangulation on the 13 real OpenCV stereo chessboard pairs (9x6 inner
// corners, 25 mm squares). Calibrated once for the whole suite.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "mealassist/common/error.hpp"
#include "mealassist/io/stereo_images.hpp"
#include "mealassist/stereo/experiment.hpp"
#include "temp_dir.hpp"

namespace mealassist::io {
namespace {

using namespace mealassist::stereo;

class RealPairs : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const std::string dir = stereo::testing::opencv_pairs_dir();
    if (dir.empty()) return;
    pairs_ = std::make_unique<DetectedPairs>(
        detect_pairs(pair_images(dir + "/left[0-9]*.jpg", dir + "/right[0-9]*.jpg"), 9, 6, 25.0));
    calib_ = std::make_unique<StereoCalibration>(calibrate_stereo(pairs_->observations));
  }
  static void TearDownTestSuite() {
    pairs_.reset();
    calib_.reset();
  }
  void SetUp() override {
    if (!calib_)
      GTEST_SKIP() << "OpenCV sample stereo pairs not found in " << MEALASSIST_OPENCV_SAMPLES
                   << " or " << MEALASSIST_SHARED_DATA << "/opencv_stereo_chessboard";
  }
  static SpacingStats spacing(ModelKind k) {
    const auto m = make_model(k, *calib_);
    SpacingAccumulator acc;
    for (size_t i = 0; i < pairs_->observations.left.size(); ++i)
      acc.add_board(*m, pairs_->observations.left[i], pairs_->observations.right[i], 9, 6, 25.0);
    return acc.stats();
  }
  static std::unique_ptr<DetectedPairs> pairs_;
  static std::unique_ptr<StereoCalibration> calib_;
};
std::unique_ptr<DetectedPairs> RealPairs::pairs_;
std::unique_ptr<StereoCalibration> RealPairs::calib_;

TEST_F(RealPairs, CalibrationUsesAllPairsAndMatchesOpenCvSampleRms) {
  EXPECT_EQ(pairs_->used.size(), 13u);
  EXPECT_TRUE(pairs_->skipped.empty());
  // OpenCV's samples/cpp/stereo_calib.cpp (-w=9 -h=6 -s=25) reports on these pairs:
  // "RMS error=0.634183", "average epipolar err = 0.445411" (OpenCV 4.6, measured here).
  EXPECT_LE(calib_->rms_reprojection_px, 0.25);  // measured 0.201 px (15x15 sub-pixel window)
  EXPECT_LE(calib_->opencv_sample_epipolar_px, 0.445);
  EXPECT_LT(calib_->rms_epipolar_px, 0.4);
  EXPECT_NEAR(calib_->angle.baseline_mm, 83.4, 1.5);  // ~0.084 m per the data's notes
}

TEST_F(RealPairs, TriangulatedCornerSpacingIsTheSquareSize) {
  for (ModelKind k : {ModelKind::kPinhole, ModelKind::kAngle}) {
    const SpacingStats s = spacing(k);
    EXPECT_EQ(s.spacings, 13 * 93) << to_string(k);
    EXPECT_EQ(s.corners_failed, 0) << to_string(k);
    // Measured: |mean - 25| 0.006 mm, mean |spacing - 25| 0.117 (pinhole) / 0.122 (angle) mm,
    // RMS 0.164 / 0.170, worst 1.05 / 1.08 mm. The bounds leave ~25 % headroom; the target
    // "mean |spacing - 25 mm| <= 0.1 mm" read as the mean of |error| is NOT met (docs/stereo.md).
    EXPECT_LE(std::abs(s.mean_mm - 25.0), 0.03) << to_string(k);
    EXPECT_LE(s.mean_abs_error_mm, 0.15) << to_string(k);
    EXPECT_LE(s.rms_error_mm, 0.22) << to_string(k);
    EXPECT_LE(s.worst_error_mm, 1.5) << to_string(k);
  }
  // The uncorrected thesis model, on the same corners, is visibly worse.
  EXPECT_GT(spacing(ModelKind::kAngleThesis).rms_error_mm,
            2 * spacing(ModelKind::kPinhole).rms_error_mm);
}

TEST_F(RealPairs, WrongSizeImageIsNamed) {
  stereo::testing::TempDir tmp;
  const std::string dir = stereo::testing::opencv_pairs_dir();
  cv::Mat small;
  cv::resize(cv::imread(dir + "/left02.jpg"), small, cv::Size(320, 240));
  cv::imwrite(tmp.file("left01.jpg"), cv::imread(dir + "/left01.jpg"));
  cv::imwrite(tmp.file("right01.jpg"), cv::imread(dir + "/right01.jpg"));
  cv::imwrite(tmp.file("left02.jpg"), small);
  cv::imwrite(tmp.file("right02.jpg"), cv::imread(dir + "/right02.jpg"));
  try {
    detect_pairs(pair_images(tmp.file("left*.jpg"), tmp.file("right*.jpg")), 9, 6, 25);
    FAIL() << "wrong-size image accepted";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("left02.jpg"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("320x240"), std::string::npos) << e.what();
  }
}

TEST(StereoImages, GlobWithoutMatchesAndUnequalCountsAreNamed) {
  stereo::testing::TempDir tmp;
  try {
    expand_glob(tmp.file("nothing*.png"));
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("nothing*.png"), std::string::npos);
  }
  const cv::Mat grey(48, 64, CV_8UC1, cv::Scalar(128));
  for (const char* n : {"l1.png", "l2.png", "l3.png", "r1.png", "r2.png"})
    cv::imwrite(tmp.file(n), grey);
  try {
    pair_images(tmp.file("l*.png"), tmp.file("r*.png"));
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("matches 3 files"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("matches 2"), std::string::npos) << e.what();
  }
  const auto sorted = expand_glob(tmp.file("l*.png"));
  ASSERT_EQ(sorted.size(), 3u);
  EXPECT_LT(sorted[0], sorted[1]);
}

TEST(StereoImages, GlobOddOnesAreTheNamesThatDoNotFitTheOthersWithANarrowerGlob) {
  stereo::testing::TempDir tmp;
  const cv::Mat grey(48, 64, CV_8UC1, cv::Scalar(128));
  for (const char* n : {"left.png", "left01.png", "left02.png", "left10.png", "left_x.png"})
    cv::imwrite(tmp.file(n), grey);
  const std::string pattern = tmp.file("left*.png");
  const GlobOddOnes odd = glob_odd_ones(pattern, expand_glob(pattern));
  EXPECT_EQ(odd.files, (std::vector<std::string>{tmp.file("left.png"), tmp.file("left_x.png")}));
  EXPECT_EQ(odd.narrower, tmp.file("left[0-9]*.png"));
  ASSERT_EQ(expand_glob(odd.narrower).size(), 3u);
  // All of one shape: nothing odd, no suggestion.
  const GlobOddOnes none = glob_odd_ones(odd.narrower, expand_glob(odd.narrower));
  EXPECT_TRUE(none.files.empty());
  EXPECT_TRUE(none.narrower.empty());
}

TEST(StereoImages, PairsWithoutABoardAreSkippedAndNamed) {
  stereo::testing::TempDir tmp;
  const cv::Mat grey(480, 640, CV_8UC1, cv::Scalar(128));
  cv::imwrite(tmp.file("left1.png"), grey);
  cv::imwrite(tmp.file("right1.png"), grey);
  const DetectedPairs d =
      detect_pairs(pair_images(tmp.file("left*.png"), tmp.file("right*.png")), 9, 6, 25);
  EXPECT_TRUE(d.used.empty());
  ASSERT_EQ(d.skipped.size(), 1u);
  EXPECT_NE(d.skipped[0].find("left1.png + right1.png"), std::string::npos) << d.skipped[0];
  EXPECT_NE(d.skipped[0].find("left and right"), std::string::npos) << d.skipped[0];
}

TEST(StereoImages, UnreadableImageAndBadBoardTextAreErrors) {
  stereo::testing::TempDir tmp;
  std::ofstream(tmp.file("broken.jpg")) << "not a jpeg";
  EXPECT_THROW(detect_chessboard(tmp.file("broken.jpg"), 9, 6), IoError);
  int c = 0, r = 0;
  parse_board("9x6", c, r);
  EXPECT_EQ(c, 9);
  EXPECT_EQ(r, 6);
  EXPECT_THROW(parse_board("9by6", c, r), UsageError);
  EXPECT_THROW(parse_board("1x6", c, r), UsageError);
  EXPECT_THROW(parse_board("x6", c, r), UsageError);
}

}  // namespace
}  // namespace mealassist::io
