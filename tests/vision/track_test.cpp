// Frame-to-frame detection (Detector::detect with a FaceTrack, DetectorConfig::track_*): a
// tracked face keeps its points without a search, a lost face is searched afresh over the whole
// frame, an empty stream is scanned a slice per frame, and nothing is tracked onto a frame
// whose face has gone.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <string>
#include <vector>

#include "mealassist/common/error.hpp"
#include "mealassist/io/image_file.hpp"
#include "mealassist/io/synthetic_face.hpp"
#include "mealassist/vision/align.hpp"
#include "mealassist/vision/detector.hpp"

namespace {

using namespace mealassist;
using vision::DetectionResult;
using vision::Detector;
using vision::DetectorConfig;
using vision::FaceTrack;

io::SyntheticFace face_at(double cx, double cy, double open = 1.0, double width = 200.0) {
  io::SyntheticFaceParams p;
  p.centre_x_px = cx;
  p.centre_y_px = cy;
  p.mouth_open = open;
  p.face_width_px = width;
  return io::render_synthetic_face(p);
}

double dist(const vision::PointF& a, const cv::Point2d& b) {
  return std::hypot(a.x - b.x, a.y - b.y);
}

// Half the drawn nostril-to-mouth distance: the learned points' tolerance on drawn faces
// (align_tests.cpp says why).
double tolerance(const io::SyntheticFaceTruth& t) {
  return 0.5 *
         std::hypot(t.mouth_centre.x - t.nostril_centre.x, t.mouth_centre.y - t.nostril_centre.y);
}

TEST(FaceTrack, AMovingFaceIsTrackedFrameToFrameAndKeepsItsPoints) {
  Detector det(DetectorConfig::defaults());
  FaceTrack track;
  DetectionResult r;
  int tracked = 0;
  for (int k = 0; k < 12; ++k) {
    // 4 px right and 2 px down per frame, the mouth closing over the last frames.
    const double open = k < 8 ? 1.0 : 0.0;
    const auto f = face_at(300 + 4.0 * k, 230 + 2.0 * k, open);
    det.detect(io::view_of(f.bgr), track, r);
    ASSERT_TRUE(r.shape_found) << "frame " << k << ": " << vision::to_string(r.reason);
    EXPECT_EQ(r.tracked, k > 0) << "frame " << k;
    tracked += r.tracked ? 1 : 0;
    const double tol = tolerance(f.truth);
    EXPECT_LT(dist(r.nostril_centre, f.truth.nostril_centre), tol) << "frame " << k;
    EXPECT_LT(dist(r.mouth_centre, f.truth.mouth_centre), tol) << "frame " << k;
    EXPECT_GT(r.face_score, vision::AlignModel::builtin().face_threshold);
    // The same answer as a fresh search of the frame.
    Detector fresh(DetectorConfig::defaults());
    const DetectionResult& g = fresh.detect(io::view_of(f.bgr));
    EXPECT_EQ(r.reason, g.reason) << "frame " << k;
    EXPECT_LT(std::hypot(r.mouth_centre.x - g.mouth_centre.x, r.mouth_centre.y - g.mouth_centre.y),
              0.25 * tol)
        << "frame " << k;
    track = vision::next_track(r, track);
    EXPECT_TRUE(track.has_face);
  }
  EXPECT_EQ(tracked, 11);
}

TEST(FaceTrack, AFaceThatLeavesIsNotTrackedOntoTheEmptyFrame) {
  Detector det(DetectorConfig::defaults());
  FaceTrack track;
  DetectionResult r;
  const auto f = face_at(320, 240);
  det.detect(io::view_of(f.bgr), track, r);
  ASSERT_TRUE(r.shape_found);
  track = vision::next_track(r, track);
  // The same background without the face, then skin-coloured noise where the face was.
  const cv::Mat empty(f.bgr.size(), CV_8UC3, f.bgr.at<cv::Vec3b>(5, 5));
  cv::Mat blob = empty.clone();
  cv::RNG rng(7);
  cv::Mat patch = blob(cv::Rect(220, 110, 200, 260));
  rng.fill(patch, cv::RNG::NORMAL, cv::Scalar(70, 100, 150), cv::Scalar(20, 20, 20));
  for (const cv::Mat* img : std::vector<const cv::Mat*>{&empty, &blob}) {
    FaceTrack t = track;
    det.detect(io::view_of(*img), t, r);
    EXPECT_FALSE(r.shape_found) << vision::to_string(r.reason);
    EXPECT_FALSE(r.tracked);
    EXPECT_FALSE(r.mouth_open);
    // Lost after a face: the whole frame was scanned, not a slice.
    EXPECT_EQ(r.scan_slices, 1);
    t = vision::next_track(r, t);
    EXPECT_FALSE(t.has_face);
    EXPECT_EQ(t.frames_without_face, 1);
  }
}

TEST(FaceTrack, AFaceThatJumpsIsFoundAfreshWhereItNowIs) {
  Detector det(DetectorConfig::defaults());
  FaceTrack track;
  DetectionResult r;
  const auto a = face_at(180, 240, 1.0, 160);
  det.detect(io::view_of(a.bgr), track, r);
  ASSERT_TRUE(r.shape_found);
  track = vision::next_track(r, track);
  const auto b = face_at(470, 240, 1.0, 160);  // across the frame in one frame
  det.detect(io::view_of(b.bgr), track, r);
  ASSERT_TRUE(r.shape_found) << vision::to_string(r.reason);
  EXPECT_FALSE(r.tracked);
  EXPECT_LT(dist(r.mouth_centre, b.truth.mouth_centre), tolerance(b.truth));
}

TEST(FaceTrack, AnEmptyStreamIsScannedASliceAFrameAndCoveredEveryNFrames) {
  DetectorConfig c = DetectorConfig::defaults();
  ASSERT_GT(c.align_search_scales, 0);
  ASSERT_EQ(c.track_scan_slices, 8);
  const cv::Mat grey(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
  Detector whole(c);
  const int all_windows = whole.detect(io::view_of(grey)).search_windows;
  ASSERT_GT(all_windows, 8);
  Detector det(c);
  FaceTrack track;
  // A face gone for a moment still gets the whole search ...
  for (int k = 1; k <= c.track_slice_after; ++k) {
    track.frames_without_face = k;
    EXPECT_EQ(det.detect(io::view_of(grey)).search_windows, all_windows);
    DetectionResult full;
    det.detect(io::view_of(grey), track, full);
    EXPECT_EQ(full.scan_slices, 1) << k;
    EXPECT_EQ(full.search_windows, all_windows) << k;
  }
  // ... and after track_slice_after frames without one, the slices.
  track.frames_without_face = c.track_slice_after + 1;
  DetectionResult r;
  std::set<int> slices;
  int windows = 0;
  for (int k = 0; k < 16; ++k) {
    det.detect(io::view_of(grey), track, r);
    EXPECT_FALSE(r.shape_found);
    EXPECT_EQ(r.scan_slices, 8);
    slices.insert(r.scan_slice);
    if (k < 8) windows += r.search_windows;
    EXPECT_LE(r.search_windows, (all_windows + 7) / 8);
    track = vision::next_track(r, track);
  }
  EXPECT_EQ(slices, (std::set<int>{0, 1, 2, 3, 4, 5, 6, 7}));
  EXPECT_EQ(c.track_slice_after, 15);
  EXPECT_EQ(windows, all_windows);  // eight frames cover every window once
}

TEST(FaceTrack, APersonSittingDownInAnEmptyStreamIsFoundOnTheFirstFrame) {
  Detector det(DetectorConfig::defaults());
  FaceTrack track;
  track.frames_without_face = 37;
  DetectionResult r;
  const auto f = face_at(330, 250);
  det.detect(io::view_of(f.bgr), track, r);
  ASSERT_TRUE(r.shape_found) << vision::to_string(r.reason);
  EXPECT_FALSE(r.tracked);
  EXPECT_LT(dist(r.nostril_centre, f.truth.nostril_centre), tolerance(f.truth));
}

TEST(FaceTrack, TrackingOffOrNoTrackIsTheFreshSearch) {
  const auto f = face_at(320, 240);
  DetectorConfig off = DetectorConfig::defaults();
  off.track_faces = false;
  off.track_scan_slices = 1;
  Detector a(DetectorConfig::defaults()), b(off);
  DetectionResult first, fresh, untracked;
  a.detect(io::view_of(f.bgr), first);
  ASSERT_TRUE(first.shape_found);
  const FaceTrack t = vision::next_track(first, FaceTrack{});
  b.detect(io::view_of(f.bgr), t, untracked);
  a.detect(io::view_of(f.bgr), fresh);
  EXPECT_FALSE(untracked.tracked);
  EXPECT_EQ(untracked.reason, fresh.reason);
  for (std::size_t i = 0; i < fresh.shape.size(); ++i) {
    EXPECT_EQ(untracked.shape[i].x, fresh.shape[i].x);
    EXPECT_EQ(untracked.shape[i].y, fresh.shape[i].y);
  }
  // An empty track is the fresh search as well (no slice: the previous frame is unknown).
  DetectionResult none;
  a.detect(io::view_of(f.bgr), FaceTrack{}, none);
  EXPECT_EQ(none.reason, fresh.reason);
  EXPECT_EQ(none.scan_slices, 1);
}

TEST(FaceTrack, NextTrackCountsFramesWithoutAFace) {
  DetectionResult none;
  FaceTrack t;
  t = vision::next_track(none, t);
  EXPECT_FALSE(t.has_face);
  EXPECT_EQ(t.frames_without_face, 1);
  t = vision::next_track(none, t);
  EXPECT_EQ(t.frames_without_face, 2);
  DetectionResult face;
  face.shape_found = true;
  face.shape[0] = {12.0, 34.0};
  face.track_shape[0] = {13.0, 34.0};
  t = vision::next_track(face, t);
  EXPECT_TRUE(t.has_face);
  EXPECT_EQ(t.frames_without_face, 0);
  EXPECT_EQ(t.shape[0].x, 13.0);  // the points before the lip trees
  t = vision::next_track(none, t);
  EXPECT_EQ(t.frames_without_face, 1);
  t.frames_without_face = 1 << 30;  // a long empty stretch wraps, it does not overflow
  t = vision::next_track(none, t);
  EXPECT_EQ(t.frames_without_face, 1);
}

// A face whose score falls under the find bar (here: the bar raised above what this face
// scores, as a spoon across the mouth lowers the score) is kept on the looser tracking bar,
// for track_keep_frames frames in a row at most; without that bar it is lost.
// The track after a fresh search of the face (has_face false when it was not found).
FaceTrack track_of(Detector& det, const io::SyntheticFace& f) {
  DetectionResult r;
  det.detect(io::view_of(f.bgr), r);
  return vision::next_track(r, FaceTrack{});
}

TEST(FaceTrack, AFaceUnderTheFindBarIsKeptOnTheTrackingBarForALimitedTime) {
  const auto f = face_at(320, 240);
  Detector first(DetectorConfig::defaults());
  const FaceTrack seen = track_of(first, f);
  ASSERT_TRUE(seen.has_face);
  DetectionResult r;
  first.detect(io::view_of(f.bgr), seen, r);  // its tracked score
  ASSERT_TRUE(r.tracked);
  const double threshold = vision::AlignModel::builtin().face_threshold;
  DetectorConfig c = DetectorConfig::defaults();
  // The find bar above what this face scores (its tracked points circle: 0.3 over this frame's),
  // the tracking bar under it.
  c.align_face_margin = r.face_score - threshold + 0.3;
  c.track_keep_margin = -0.6;
  c.track_keep_frames = 3;
  Detector det(c);
  DetectionResult fresh;
  det.detect(io::view_of(f.bgr), fresh);
  EXPECT_FALSE(fresh.shape_found) << "a fresh search passes the raised bar";
  FaceTrack t = seen;
  for (int k = 0; k < 3; ++k) {
    det.detect(io::view_of(f.bgr), t, r);
    ASSERT_TRUE(r.shape_found) << "frame " << k << ": " << vision::to_string(r.reason);
    EXPECT_TRUE(r.tracked);
    EXPECT_TRUE(r.kept_weak);
    EXPECT_LT(r.face_score, threshold + c.align_face_margin);
    EXPECT_LT(dist(r.mouth_centre, f.truth.mouth_centre), tolerance(f.truth)) << "frame " << k;
    t = vision::next_track(r, t);
    EXPECT_EQ(t.weak_frames, k + 1);
  }
  det.detect(io::view_of(f.bgr), t, r);  // the fourth in a row: searched afresh, not kept
  EXPECT_FALSE(r.shape_found);
  EXPECT_FALSE(r.kept_weak);
  // The tracking bar as strict as the find bar: not kept.
  c.track_keep_margin = 0.0;
  Detector strict(c);
  strict.detect(io::view_of(f.bgr), seen, r);
  EXPECT_FALSE(r.shape_found);
  // A face that passes the find bar is not weak, and clears the count.
  first.detect(io::view_of(f.bgr), t, r);
  EXPECT_TRUE(r.tracked);
  EXPECT_FALSE(r.kept_weak);
  EXPECT_EQ(vision::next_track(r, t).weak_frames, 0);
}

// A face that moved to where the tracked points' window no longer reaches: with the find bar
// raised over what the face scores, the search's best candidate (under the find bar, over the
// tracking bar) is kept only where the tracked face was. A face seen elsewhere is not.
TEST(FaceTrack, TheSearchsBestUnderTheFindBarIsKeptOnlyWhereTheTrackedFaceWas) {
  const auto here = face_at(320, 240);
  Detector first(DetectorConfig::defaults());
  DetectionResult r;
  first.detect(io::view_of(here.bgr), r);
  ASSERT_TRUE(r.shape_found);
  const double threshold = vision::AlignModel::builtin().face_threshold;
  DetectorConfig c = DetectorConfig::defaults();
  c.align_face_margin = r.face_score - threshold + 0.3;  // this face no longer passes afresh
  c.track_keep_margin = -0.6;
  c.track_keep_frames = 3;
  Detector fresh(c);
  const double best = fresh.detect(io::view_of(here.bgr)).face_score;  // the search's best
  ASSERT_LT(best, threshold + c.align_face_margin);
  ASSERT_GT(best, threshold + c.align_face_margin + c.track_keep_margin);
  // The track: the face's points turned upside down about their centre (the same window, but
  // points the tracked alignment starts badly from), moved by a tenth of that window (the same
  // place) or by 200 px (another place).
  double mx = 0, my = 0;
  for (const auto& p : r.shape) mx += p.x / 68, my += p.y / 68;
  const double side = vision::AlignModel::builtin().window_of(vision::to_align_frame(r.shape)).side;
  for (const double dx : {0.1 * side, -200.0}) {
    FaceTrack t = vision::next_track(r, FaceTrack{});
    for (std::size_t q = 0; q < t.shape.size(); ++q)
      t.shape[q] = {2 * mx - r.shape[q].x + dx, 2 * my - r.shape[q].y};
    Detector det(c);
    DetectionResult k;
    det.detect(io::view_of(here.bgr), t, k);
    if (dx > 0) {
      ASSERT_TRUE(k.shape_found) << vision::to_string(k.reason);
      EXPECT_TRUE(k.kept_weak);
      EXPECT_GE(k.face_score, best - 1e-9);  // at least the search's best
      EXPECT_LT(k.face_score, threshold + c.align_face_margin);
      EXPECT_LT(dist(k.mouth_centre, here.truth.mouth_centre), tolerance(here.truth));
    } else {
      EXPECT_FALSE(k.shape_found) << "a face under the find bar taken where none was tracked";
      EXPECT_FALSE(k.kept_weak);
    }
  }
}

// The looser bar keeps no face on a photo without one: a tracked face followed by each of
// OpenCV's face-free sample photos (the false-face test's) at the same size.
TEST(FaceTrack, TheTrackingBarKeepsNoFaceOnFaceFreePhotos) {
  const std::string dir = "/usr/share/doc/opencv-doc/examples/data/";
  const auto f = face_at(320, 240);
  Detector det(DetectorConfig::defaults());
  const FaceTrack seen = track_of(det, f);
  ASSERT_TRUE(seen.has_face);
  DetectionResult r;
  int photos = 0;
  for (const char* name :
       {"fruits.jpg",     "building.jpg",     "home.jpg",         "baboon.jpg",
        "apple.jpg",      "orange.jpg",       "board.jpg",        "smarties.png",
        "stuff.jpg",      "starry_night.jpg", "aero1.jpg",        "aero3.jpg",
        "leuvenA.jpg",    "leuvenB.jpg",      "butterfly.jpg",    "squirrel_cls.jpg",
        "chicky_512.png", "rubberwhale1.png", "ela_original.jpg", "licenseplate_motion.jpg"}) {
    std::string why;
    const cv::Mat photo = io::try_load_image_bgr(dir + name, why);
    if (photo.empty()) continue;
    ++photos;
    cv::Mat frame;
    cv::resize(photo, frame, f.bgr.size());
    det.detect(io::view_of(frame), seen, r);
    EXPECT_FALSE(r.kept_weak) << name << ": face score " << r.face_score;
    EXPECT_FALSE(r.tracked) << name;
  }
  if (photos == 0) GTEST_SKIP() << dir << " has none of the photos (Debian opencv-doc)";
}

TEST(FaceTrack, ScanSlicesOutOfRangeAreRefusedByName) {
  DetectorConfig c = DetectorConfig::defaults();
  c.track_scan_slices = 0;
  EXPECT_THROW(c.validate(), ConfigError);
  c.track_scan_slices = 17;
  try {
    c.validate();
    ADD_FAILURE() << "17 slices accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("track_scan_slices"), std::string::npos) << e.what();
  }
}

}  // namespace
