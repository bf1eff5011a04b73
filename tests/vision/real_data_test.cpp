// The detector on real photos (../shared/data, skipped when absent): whatever it finds, the
// result is self-consistent. Accuracy on real data is measured by `mealassist evaluate`.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "mealassist/io/image_file.hpp"
#include "mealassist/vision/detector.hpp"

namespace {

namespace fs = std::filesystem;
using namespace mealassist;

/// Webcam-like 640 x 480 crops (face a third of the width) of the first n annotated faces.
std::vector<cv::Mat> real_crops(const fs::path& dir, std::size_t n) {
  std::vector<fs::path> pts;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().extension() == ".pts") pts.push_back(e.path());
  std::sort(pts.begin(), pts.end());
  std::vector<cv::Mat> out;
  for (const auto& p : pts) {
    if (out.size() >= n) break;
    std::ifstream in(p);
    std::string tok;
    std::vector<float> v;
    while (in >> tok) {
      try {
        v.push_back(std::stof(tok));
      } catch (...) {
      }
    }
    if (v.size() < 136) continue;
    v.erase(v.begin(), v.end() - 136);  // drop a "version: 1 n_points: 68" header
    float x0 = 1e9f, y0 = 1e9f, x1 = -1e9f, y1 = -1e9f;
    for (std::size_t i = 0; i < 136; i += 2) {
      x0 = std::min(x0, v[i]);
      x1 = std::max(x1, v[i]);
      y0 = std::min(y0, v[i + 1]);
      y1 = std::max(y1, v[i + 1]);
    }
    fs::path img_path = p;
    img_path.replace_extension(".jpg");
    if (!fs::exists(img_path)) img_path.replace_extension(".png");
    const cv::Mat img = cv::imread(img_path.string());
    if (img.empty()) continue;
    const double fw = std::max(x1 - x0, 0.75f * (y1 - y0)), s = 640.0 / (3.0 * fw);
    const cv::Matx23d m(s, 0, 320 - (x0 + x1) / 2 * s, 0, s, 240 - (y0 + y1) / 2 * s);
    cv::Mat crop;
    cv::warpAffine(img, crop, m, {640, 480}, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    out.push_back(crop);
  }
  return out;
}

bool inside(const vision::RectI& in, const vision::RectI& outer) {
  return in.x >= outer.x && in.y >= outer.y && in.x + in.width <= outer.x + outer.width &&
         in.y + in.height <= outer.y + outer.height;
}

TEST(RealData, ResultsAreSelfConsistentOnRealFaces) {
  const fs::path root(MEALASSIST_SHARED_DATA);
  std::vector<cv::Mat> crops;
  for (const char* sub : {"lfpw_300w_sample_superviseddescent", "afw_300w/images_and_pts"})
    for (auto& c : real_crops(root / sub, 20)) crops.push_back(c);
  if (crops.empty()) GTEST_SKIP() << "no real data in " << root << " (see SPEC section 9)";
  const vision::RectI frame{0, 0, 640, 480};
  int faces = 0;
  for (const char* preset : {"thesis", "default"}) {
    vision::Detector det(vision::DetectorConfig::preset(preset));
    for (std::size_t i = 0; i < crops.size(); ++i) {
      const auto& r = det.detect(io::view_of(crops[i]));
      SCOPED_TRACE(std::string(preset) + " crop " + std::to_string(i) + " " +
                   std::string(vision::to_string(r.reason)));
      EXPECT_NE(r.reason, vision::Reason::bad_input);
      if (!r.face_found) {
        EXPECT_TRUE(r.reason == vision::Reason::no_skin || r.reason == vision::Reason::no_face);
        continue;
      }
      ++faces;
      EXPECT_TRUE(inside(r.face, frame));
      EXPECT_TRUE(inside(r.coarse_face, frame));
      EXPECT_GE(r.candidate_count, 0);
      EXPECT_LE(r.candidate_count, vision::kMaxNostrilCandidates);
      for (int k = 0; k < r.candidate_count; ++k)
        EXPECT_TRUE(inside(r.candidates[static_cast<std::size_t>(k)].box, r.face));
      if (!r.nostrils_found) {
        EXPECT_EQ(r.reason, vision::Reason::no_nostril_pair);
        continue;
      }
      ASSERT_GE(r.pair_first, 0);
      ASSERT_LT(r.pair_second, r.candidate_count);
      EXPECT_LT(r.nostril_left.x, r.nostril_right.x);
      EXPECT_LT(std::abs(r.pair_slope), det.config().pair_slope_max);
      if (r.head_down) {
        EXPECT_EQ(r.reason, vision::Reason::head_down);
        EXPECT_FALSE(r.mouth_found);
        continue;
      }
      ASSERT_TRUE(r.mouth_searched);
      // The mouth rectangle lies below the nostril line, on its perpendicular bisector.
      const double ca = std::cos(r.mouth_search.angle_rad), sa = std::sin(r.mouth_search.angle_rad);
      const double du = r.mouth_search.centre.x - r.nostril_centre.x,
                   dv = r.mouth_search.centre.y - r.nostril_centre.y;
      EXPECT_NEAR(du * ca + dv * sa, 0.0, 1e-6);
      EXPECT_GT(-du * sa + dv * ca, 0.0);
      EXPECT_EQ(r.reason, r.mouth_open ? vision::Reason::ok : vision::Reason::mouth_closed);
      if (r.mouth_found) {
        EXPECT_NEAR(r.mouth_area_norm, static_cast<double>(r.mouth_area_px) / r.face.area(), 1e-12);
      }
    }
  }
  EXPECT_GT(faces, 0);
}

}  // namespace
