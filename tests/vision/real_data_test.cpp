// The detector on real photos (../shared/data, skipped when absent): whatever it finds, the
// result is self-consistent, for the thesis preset, the default preset's blob pipeline and the
// default preset (learned alignment). Accuracy on real data is measured by `mealassist evaluate`.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "mealassist/io/image_file.hpp"
#include "mealassist/vision/align.hpp"
#include "mealassist/vision/detector.hpp"
#include "vision/presets.hpp"

namespace {

namespace fs = std::filesystem;
using namespace mealassist;

/// Webcam-like 640 x 480 crops (face a third of the width) of the first n annotated faces;
/// with `truth`, also each crop's 68 annotated points in the crop (OpenCV pixel convention).
std::vector<cv::Mat> real_crops(const fs::path& dir, std::size_t n,
                                std::vector<std::vector<cv::Point2d>>* truth = nullptr) {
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
    if (truth) {  // .pts points are 1-based
      std::vector<cv::Point2d> t;
      for (std::size_t i = 0; i < 136; i += 2)
        t.emplace_back(s * (v[i] - 1.0) + m(0, 2), s * (v[i + 1] - 1.0) + m(1, 2));
      truth->push_back(std::move(t));
    }
  }
  return out;
}

/// The crops of the first n faces of each of `subs` (folders under ../shared/data), in order;
/// with `truth`, their annotated points too.
std::vector<cv::Mat> shared_crops(std::initializer_list<const char*> subs, std::size_t n,
                                  std::vector<std::vector<cv::Point2d>>* truth = nullptr) {
  std::vector<cv::Mat> crops;
  for (const char* sub : subs)
    for (auto& c : real_crops(fs::path(MEALASSIST_SHARED_DATA) / sub, n, truth)) crops.push_back(c);
  return crops;
}

bool inside(const vision::RectI& in, const vision::RectI& outer) {
  return in.x >= outer.x && in.y >= outer.y && in.x + in.width <= outer.x + outer.width &&
         in.y + in.height <= outer.y + outer.height;
}

// The blob-pipeline invariants (candidates, pair indices, the mouth search rectangle): the
// thesis preset and the default preset's blob pipeline (learned_alignment off).
void expect_blob_result_consistent(const vision::DetectionResult& r,
                                   const vision::DetectorConfig& cfg) {
  const vision::RectI frame{0, 0, 640, 480};
  EXPECT_TRUE(inside(r.coarse_face, frame));
  EXPECT_GE(r.candidate_count, 0);
  EXPECT_LE(r.candidate_count, vision::kMaxNostrilCandidates);
  for (int k = 0; k < r.candidate_count; ++k)
    EXPECT_TRUE(inside(r.candidates[static_cast<std::size_t>(k)].box, r.face));
  if (!r.nostrils_found) {
    EXPECT_EQ(r.reason, vision::Reason::no_nostril_pair);
    return;
  }
  ASSERT_GE(r.pair_first, 0);
  ASSERT_LT(r.pair_second, r.candidate_count);
  EXPECT_LT(r.nostril_left.x, r.nostril_right.x);
  EXPECT_LT(std::abs(r.pair_slope), cfg.pair_slope_max);
  if (r.head_down) {
    EXPECT_EQ(r.reason, vision::Reason::head_down);
    EXPECT_FALSE(r.mouth_found);
    return;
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

// The learned alignment's invariants (the default preset): a face is the 68 points' bounding
// box with a face score above the model's threshold, nostrils / mouth / eyes are the points'
// derivations, open is the open score above its threshold.
void expect_aligned_result_consistent(const vision::DetectionResult& r,
                                      const vision::DetectorConfig& cfg) {
  const vision::AlignModel& m = vision::AlignModel::builtin();
  EXPECT_EQ(r.candidate_count, 0);  // no dark blobs are searched
  EXPECT_EQ(r.shape_found, r.face_found);
  ASSERT_TRUE(r.shape_found);
  EXPECT_GT(r.face_score, m.face_threshold + cfg.align_face_margin);
  vision::Shape68 s;
  std::copy(r.shape.begin(), r.shape.end(), s.begin());
  const vision::ShapePoints d = vision::derive(s);
  EXPECT_DOUBLE_EQ(r.nostril_centre.x, d.nostril_mid.x);
  EXPECT_DOUBLE_EQ(r.nostril_centre.y, d.nostril_mid.y);
  EXPECT_DOUBLE_EQ(r.nostril_left.x, d.nostril_left.x);
  EXPECT_DOUBLE_EQ(r.nostril_right.y, d.nostril_right.y);
  EXPECT_TRUE(r.nostrils_found);
  EXPECT_TRUE(r.eyes_found);
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (const vision::PointF& p : s) {
    x0 = std::min(x0, p.x);
    y0 = std::min(y0, p.y);
    x1 = std::max(x1, p.x);
    y1 = std::max(y1, p.y);
  }
  // The face rectangle is the points' bounding box (whole pixels), clipped to the frame.
  EXPECT_LE(r.face.x, std::max(0.0, x0) + 1.0);
  EXPECT_LE(r.face.y, std::max(0.0, y0) + 1.0);
  EXPECT_GE(r.face.x + r.face.width, std::min(640.0, x1) - 1.0);
  EXPECT_GE(r.face.y + r.face.height, std::min(480.0, y1) - 1.0);
  if (r.head_down) {
    EXPECT_EQ(r.reason, vision::Reason::head_down);
    EXPECT_FALSE(r.mouth_found);
    EXPECT_FALSE(r.mouth_open);
    return;
  }
  ASSERT_TRUE(r.mouth_found);
  EXPECT_DOUBLE_EQ(r.mouth_centre.x, d.mouth.x);
  EXPECT_DOUBLE_EQ(r.mouth_centre.y, d.mouth.y);
  // The preset's rule: the opening over align_open_gap, read at most the 68-point trees' own
  // lips' ratio (the tracked shape) + align_open_cap; else (gap 0) the open score.
  double read = r.opening;
  if (m.has_lips() && cfg.align_open_cap < 1.0)
    read = std::min(read, vision::derive(r.track_shape).gap_ratio + cfg.align_open_cap);
  EXPECT_EQ(r.mouth_open, cfg.align_open_gap > 0.0
                              ? std::isfinite(read) && read > cfg.align_open_gap
                              : std::isfinite(r.open_score) &&
                                    r.open_score > m.open_threshold + cfg.align_open_margin);
  EXPECT_TRUE(std::isfinite(r.opening) && r.opening >= 0.0 && r.opening <= 1.0) << r.opening;
  EXPECT_EQ(r.reason, r.mouth_open ? vision::Reason::ok : vision::Reason::mouth_closed);
}

TEST(RealData, ResultsAreSelfConsistentOnRealFaces) {
  const fs::path root(MEALASSIST_SHARED_DATA);
  const std::vector<cv::Mat> crops =
      shared_crops({"lfpw_300w_sample_superviseddescent", "afw_300w/images_and_pts"}, 20);
  if (crops.empty()) GTEST_SKIP() << "no real data in " << root << " (see SPEC section 9)";
  const vision::RectI frame{0, 0, 640, 480};
  struct Named {
    const char* name;
    vision::DetectorConfig cfg;
  };
  const Named configs[] = {{"thesis", vision::DetectorConfig::thesis()},
                           {"default blob pipeline", test::blob_defaults()},
                           {"default", vision::DetectorConfig::defaults()}};
  for (const Named& n : configs) {
    int faces = 0;
    vision::Detector det(n.cfg);
    for (std::size_t i = 0; i < crops.size(); ++i) {
      const auto& r = det.detect(io::view_of(crops[i]));
      SCOPED_TRACE(std::string(n.name) + " crop " + std::to_string(i) + " " +
                   std::string(vision::to_string(r.reason)));
      EXPECT_NE(r.reason, vision::Reason::bad_input);
      if (!r.face_found) {
        EXPECT_TRUE(r.reason == vision::Reason::no_skin || r.reason == vision::Reason::no_face);
        EXPECT_FALSE(r.mouth_open);
        continue;
      }
      ++faces;
      EXPECT_TRUE(inside(r.face, frame));
      if (n.cfg.learned_alignment)
        expect_aligned_result_consistent(r, n.cfg);
      else
        expect_blob_result_consistent(r, n.cfg);
    }
    EXPECT_GT(faces, 0) << n.name;
  }
}

// A stream with nobody in it for a while (DetectorConfig::track_*: a slice of the retries and
// of the scan a frame, the slice's best scan window through the trees): a real face that
// appears is found within one pass over the slices as often as a fresh search finds it, and
// most of them on the first frame (the skin candidate runs on every frame).
TEST(RealData, AnIdleStreamFindsWhatAFreshSearchFindsWithinOnePassOverTheSlices) {
  const fs::path root(MEALASSIST_SHARED_DATA);
  const std::vector<cv::Mat> crops =
      shared_crops({"helen_train_300w/images_and_pts", "afw_300w/images_and_pts"}, 40);
  if (crops.empty()) GTEST_SKIP() << "no real data in " << root << " (see SPEC section 9)";
  const vision::DetectorConfig c = vision::DetectorConfig::defaults();
  vision::Detector det(c);
  int fresh = 0, first = 0, within = 0;
  for (const cv::Mat& crop : crops) {
    const bool found = det.detect(io::view_of(crop)).face_found;
    fresh += found ? 1 : 0;
    vision::FaceTrack idle;
    idle.frames_without_face = c.track_slice_after + 1;
    vision::DetectionResult r;
    for (int k = 0; k < c.track_scan_slices; ++k) {
      det.detect(io::view_of(crop), idle, r);
      if (r.face_found) break;
      idle = vision::next_track(r, idle);
    }
    if (r.face_found) {
      ++within;
      first += idle.frames_without_face == c.track_slice_after + 1 ? 1 : 0;
    }
  }
  std::printf(
      "real faces: fresh search %d of %zu, idle stream first frame %d, within %d frames %d\n",
      fresh, crops.size(), first, c.track_scan_slices, within);
  EXPECT_GE(within, fresh - static_cast<int>(crops.size()) / 40);
  EXPECT_GE(5 * first, 4 * fresh);
}

// A real face held still for a second of frames (DetectorConfig::track_faces: each frame's
// trees start from the previous frame's points): it stays tracked (at most one frame in 100 is
// searched afresh, and none is the last), and its points stay as close to the annotated ones as
// a fresh search puts them (the mean over the faces of the 68 points' mean error / the
// eye-centre distance).
TEST(RealData, AStillRealFaceTrackedForASecondKeepsItsAccuracy) {
  const fs::path root(MEALASSIST_SHARED_DATA);
  std::vector<std::vector<cv::Point2d>> truth;
  const std::vector<cv::Mat> crops =
      shared_crops({"helen_train_300w/images_and_pts", "afw_300w/images_and_pts"}, 15, &truth);
  if (crops.empty()) GTEST_SKIP() << "no real data in " << root << " (see SPEC section 9)";
  vision::Detector det(vision::DetectorConfig::defaults());
  auto error = [&](const vision::DetectionResult& r, const std::vector<cv::Point2d>& t) {
    cv::Point2d el, er;
    for (int k = 0; k < 6; ++k) el += t[36 + k] / 6.0, er += t[42 + k] / 6.0;
    double e = 0;
    for (std::size_t k = 0; k < 68; ++k)
      e += cv::norm(cv::Point2d(r.shape[k].x, r.shape[k].y) - t[k]);
    return e / 68.0 / cv::norm(el - er);
  };
  int faces = 0, tracked = 0, searched = 0;
  double fresh_error = 0, tracked_error = 0;
  for (std::size_t i = 0; i < crops.size(); ++i) {
    const vision::RgbView v = io::view_of(crops[i]);
    vision::DetectionResult fresh;
    det.detect(v, fresh);
    if (!fresh.shape_found) continue;
    ++faces;
    vision::FaceTrack t = vision::next_track(fresh, vision::FaceTrack{});
    vision::DetectionResult r;
    for (int k = 0; k < 30; ++k) {
      det.detect(v, t, r);
      ASSERT_TRUE(r.shape_found) << "crop " << i << " frame " << k;
      searched += r.tracked ? 0 : 1;
      t = vision::next_track(r, t);
    }
    tracked += r.tracked ? 1 : 0;
    fresh_error += error(fresh, truth[i]);
    tracked_error += error(r, truth[i]);
  }
  std::printf(
      "%d real faces held still for 30 frames: %d still tracked, %d of %d frames searched "
      "afresh; mean point error / IOD fresh %.4f, tracked %.4f\n",
      faces, tracked, searched, 30 * faces, fresh_error / faces, tracked_error / faces);
  ASSERT_GT(faces, 0);
  EXPECT_EQ(tracked, faces);
  EXPECT_LE(100 * searched, 30 * faces);
  EXPECT_LE(tracked_error / faces, fresh_error / faces + 0.005);
}

}  // namespace
