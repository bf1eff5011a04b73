// The peer detectors (OpenCV Haar, dlib HOG + 68 landmarks) load their models and find a
// real face. Skips when the model files or ../shared/data are absent.
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "mealassist/common/error.hpp"
#include "mealassist/peers/peers.hpp"

namespace fs = std::filesystem;
using mealassist::peers::DlibFaceLandmarker;
using mealassist::peers::HaarFaceDetector;

namespace {

// LFPW image_0001 (300-W): one frontal face; its 68-point ground truth puts the outer eye
// corners at (142.5, 239.6) and (254.1, 243.5) (0-based); the 68 points' mean is (197, 288).
const fs::path kLfpwImage =
    fs::path(MEALASSIST_SHARED_DATA) / "lfpw_300w_sample_superviseddescent" / "image_0001.png";

bool contains(const cv::Rect& r, cv::Point2f p) {
  return p.x >= static_cast<float>(r.x) && p.x <= static_cast<float>(r.x + r.width) &&
         p.y >= static_cast<float>(r.y) && p.y <= static_cast<float>(r.y + r.height);
}

}  // namespace

TEST(HaarFaceDetector, ThrowsIoErrorNamingAMissingCascade) {
  try {
    HaarFaceDetector d("/nonexistent/cascade.xml");
    FAIL() << "no exception";
  } catch (const mealassist::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/cascade.xml"), std::string::npos);
  }
}

TEST(DlibFaceLandmarker, ThrowsIoErrorNamingAMissingModel) {
  try {
    DlibFaceLandmarker d("/nonexistent/shape.dat");
    FAIL() << "no exception";
  } catch (const mealassist::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/shape.dat"), std::string::npos);
  }
}

TEST(HaarFaceDetector, FindsNoFaceOnAUniformImage) {
  if (!fs::exists(MEALASSIST_HAAR_CASCADE)) GTEST_SKIP() << "missing " << MEALASSIST_HAAR_CASCADE;
  HaarFaceDetector d(MEALASSIST_HAAR_CASCADE);
  EXPECT_TRUE(d.detect(cv::Mat(480, 640, CV_8UC3, cv::Scalar(90, 120, 160))).empty());
  EXPECT_TRUE(d.detect(cv::Mat()).empty());
}

TEST(PeerDetectors, FindTheFaceOfARealPhotoAndDlibPlacesLandmarksOnIt) {
  if (!fs::exists(MEALASSIST_HAAR_CASCADE)) GTEST_SKIP() << "missing " << MEALASSIST_HAAR_CASCADE;
  if (!fs::exists(MEALASSIST_DLIB_SHAPE_MODEL))
    GTEST_SKIP() << "missing " << MEALASSIST_DLIB_SHAPE_MODEL;
  if (!fs::exists(kLfpwImage)) GTEST_SKIP() << "shared data absent: " << kLfpwImage;
  const cv::Mat img = cv::imread(kLfpwImage.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  const cv::Point2f face_centre(197.f, 288.f);

  HaarFaceDetector haar(MEALASSIST_HAAR_CASCADE);
  const auto haar_faces = haar.detect(img);
  ASSERT_FALSE(haar_faces.empty());
  bool haar_hit = false;
  for (const auto& r : haar_faces) haar_hit = haar_hit || contains(r, face_centre);
  EXPECT_TRUE(haar_hit);

  DlibFaceLandmarker dlib(MEALASSIST_DLIB_SHAPE_MODEL);
  const auto faces = dlib.detect(img);
  ASSERT_EQ(faces.size(), 1u);
  EXPECT_TRUE(contains(faces[0].box, face_centre));
  // Outer eye corners (36, 45) within 15 px of the 300-W ground truth.
  EXPECT_NEAR(faces[0].landmarks[36].x, 142.5f, 15.f);
  EXPECT_NEAR(faces[0].landmarks[45].x, 254.1f, 15.f);
  EXPECT_EQ(dlib.detect_boxes(img).size(), 1u);
}
