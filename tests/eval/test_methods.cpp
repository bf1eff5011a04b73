// mealassist's detector as an evaluated method (eval/methods.hpp): its points reach the scoring
// as the detector reports them, since both keep pixel centres on integers (OpenCV's
// convention); the thesis preset's blob centroids and the default preset's 68 points alike.
#include <gtest/gtest.h>

#include <string>

#include "mealassist/eval/methods.hpp"
#include "mealassist/io/image_file.hpp"
#include "mealassist/io/synthetic_face.hpp"
#include "mealassist/vision/detector.hpp"

namespace {

using namespace mealassist;

void expect_same(const cv::Point2f& scored, const vision::PointF& reported,
                 const std::string& what) {
  EXPECT_EQ(scored.x, static_cast<float>(reported.x)) << what;
  EXPECT_EQ(scored.y, static_cast<float>(reported.y)) << what;
}

TEST(VisionMethod, ScoresTheDetectorsPointsAndFaceBoxUnshifted) {
  io::SyntheticFaceParams p;
  p.mouth_open = 1.0;
  const io::SyntheticFace f = io::render_synthetic_face(p);
  for (const std::string preset : {"thesis", "default"}) {
    vision::Detector d(vision::DetectorConfig::preset(preset));
    const vision::DetectionResult& r = d.detect(io::view_of(f.bgr));
    ASSERT_TRUE(r.face_found && r.nostrils_found && r.mouth_found)
        << preset << ": " << vision::to_string(r.reason);
    const auto method = eval::make_vision_method(preset);
    const eval::MethodOutput o = method->run(f.bgr, {320, 240});
    ASSERT_TRUE(o.face && o.nostril_left && o.nostril_right && o.nostril_mid && o.mouth) << preset;
    EXPECT_EQ(o.face->x, static_cast<float>(r.face.x)) << preset;
    EXPECT_EQ(o.face->y, static_cast<float>(r.face.y)) << preset;
    EXPECT_EQ(o.face->width, static_cast<float>(r.face.width)) << preset;
    EXPECT_EQ(o.face->height, static_cast<float>(r.face.height)) << preset;
    expect_same(*o.nostril_left, r.nostril_left, preset + " nostril_left");
    expect_same(*o.nostril_right, r.nostril_right, preset + " nostril_right");
    expect_same(*o.nostril_mid, r.nostril_centre, preset + " nostril_mid");
    expect_same(*o.mouth, r.mouth_centre, preset + " mouth");
    // On the drawn face (truth in the same convention) the thesis's dark-blob centroids sit
    // on the drawn nostrils within a pixel, without a half-pixel shift of their own.
    if (preset == "thesis") {
      EXPECT_NEAR(o.nostril_left->x, f.truth.nostril_left.x, 1.0);
      EXPECT_NEAR(o.nostril_left->y, f.truth.nostril_left.y, 1.0);
      EXPECT_NEAR(o.nostril_right->x, f.truth.nostril_right.x, 1.0);
      EXPECT_NEAR(o.nostril_right->y, f.truth.nostril_right.y, 1.0);
    }
  }
}

}  // namespace
