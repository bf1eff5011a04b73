// Proves that Detector::detect() allocates nothing per frame once warm. This executable
// replaces the global operator new / delete with counting versions (its own binary, so the
// hook touches no other test).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <new>
#include <vector>

#include "common/counting_new.hpp"
#include "mealassist/io/image_file.hpp"
#include "mealassist/io/synthetic_face.hpp"
#include "mealassist/vision/align.hpp"
#include "mealassist/vision/detector.hpp"
#include "vision/presets.hpp"

namespace {

using namespace mealassist;

std::vector<cv::Mat> frames() {
  std::vector<cv::Mat> out;
  for (double open : {0.0, 1.0})
    for (double tilt : {-30.0, 0.0, 25.0}) {
      io::SyntheticFaceParams p;
      p.mouth_open = open;
      p.tilt_deg = tilt;
      p.centre_x_px = 300 + 10 * tilt;
      out.push_back(io::render_synthetic_face(p).bgr);
    }
  io::SyntheticFaceParams p;
  p.pitch_deg = 30;
  out.push_back(io::render_synthetic_face(p).bgr);                // head down
  out.emplace_back(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));       // no skin
  out.emplace_back(480, 640, CV_8UC3, cv::Scalar(70, 100, 150));  // all skin
  return out;
}

struct alignas(64) Overaligned {
  char bytes[64];
};

/// Hides a pointer from the optimiser, so that new / delete pairs are not elided.
template <class T>
T* keep(T* p) {
  asm volatile("" : : "g"(p) : "memory");
  return p;
}

TEST(Allocation, HookCountsEveryFormOfNew) {
  const long before = g_allocs.load();
  auto* v = keep(new std::vector<int>(100));  // new (object) + allocator new (buffer)
  delete v;
  EXPECT_EQ(g_allocs.load() - before, 2);
  const long b2 = g_allocs.load();
  delete keep(new int(1));
  delete[] keep(new int[4]);
  delete keep(new (std::nothrow) int(2));
  delete[] keep(new (std::nothrow) int[3]);
  EXPECT_EQ(g_allocs.load() - b2, 4);
  const long b3 = g_allocs.load();
  auto* o = keep(new Overaligned);  // operator new(size_t, align_val_t)
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(o) % 64, 0u);
  delete o;
  auto* oa = keep(new Overaligned[3]);  // operator new[](size_t, align_val_t)
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(oa) % 64, 0u);
  delete[] oa;
  delete keep(new (std::nothrow) Overaligned);
  delete[] keep(new (std::nothrow) Overaligned[2]);
  EXPECT_EQ(g_allocs.load() - b3, 4);
}

TEST(Allocation, DetectAllocatesNothingPerFrameOnceWarm) {
  const auto imgs = frames();
  // The blob pipeline (thesis, and the default preset with learned_alignment off) with and
  // without the eye search; the default preset (learned alignment) is the next test.
  struct Named {
    const char* name;
    vision::DetectorConfig cfg;
  };
  const Named configs[] = {{"thesis", vision::DetectorConfig::thesis()},
                           {"default blob pipeline", test::blob_defaults()}};
  for (const Named& n : configs)
    for (const bool eye_search : {false, true}) {
      vision::DetectorConfig cfg = n.cfg;
      cfg.eye_search = eye_search;
      vision::Detector det(cfg);
      det.detect(io::view_of(imgs[0]));  // warm-up: scratch buffers sized for 640 x 480
      vision::DetectionResult out;
      int ok = 0, eyes = 0;
      const long before = g_allocs.load();
      for (int round = 0; round < 5; ++round)
        for (const cv::Mat& m : imgs) {
          const vision::DetectionResult& r = det.detect(io::view_of(m));
          ok += r.reason == vision::Reason::ok;
          eyes += r.eyes_found;
          det.detect(io::view_of(m), out);
        }
      EXPECT_EQ(g_allocs.load() - before, 0) << n.name << " eye_search " << eye_search;
      EXPECT_GT(ok, 0) << n.name;  // the frames really went through the whole pipeline
      if (eye_search)
        EXPECT_GT(eyes, 0) << n.name;  // ... and through the eye search
      else
        EXPECT_EQ(eyes, 0) << n.name;
    }
}

TEST(Allocation, DefaultPresetWithLearnedAlignmentAllocatesNothingPerFrameOnceWarm) {
  const auto imgs = frames();
  for (const int candidates :
       {vision::DetectorConfig::defaults().face_candidates, vision::kMaxFaceCandidates}) {
    vision::DetectorConfig cfg = vision::DetectorConfig::defaults();
    ASSERT_TRUE(cfg.learned_alignment);
    cfg.face_candidates = candidates;
    vision::Detector det(cfg);
    det.detect(io::view_of(imgs[0]));  // warm-up
    vision::DetectionResult out;
    int ok = 0, shapes = 0, scored = 0;
    const long before = g_allocs.load();
    for (int round = 0; round < 5; ++round)
      for (const cv::Mat& m : imgs) {
        const vision::DetectionResult& r = det.detect(io::view_of(m));
        ok += r.reason == vision::Reason::ok;
        shapes += r.shape_found;
        scored += r.reason != vision::Reason::no_skin && r.reason != vision::Reason::bad_input;
        det.detect(io::view_of(m), out);
      }
    EXPECT_EQ(g_allocs.load() - before, 0) << "face_candidates " << candidates;
    // The frames went through the cascade, the face score and the open score.
    EXPECT_GT(shapes, 0) << candidates;
    EXPECT_GT(ok, 0) << candidates;
    EXPECT_GT(scored, shapes) << candidates;  // the all-skin frame is scored and refused
  }
}

// A model with opening trees (400 feature pixels, 200 trees): their pixels and sums, read on
// every found mouth, allocate nothing either.
TEST(Allocation, OpeningTreesAllocateNothingPerFrameOnceWarm) {
  auto model = std::make_shared<vision::AlignModel>(vision::AlignModel::builtin());
  vision::ErtLevel& lv = model->opening_trees;
  lv = {};  // made here, in place of the built-in model's
  lv.depth = 4;
  for (int i = 0; i < 400; ++i) {
    lv.anchor.push_back(static_cast<std::uint8_t>(i % vision::kOpeningAnchors));
    lv.delta.push_back({0.001 * (i % 17), -0.001 * (i % 13)});
  }
  for (int t = 0; t < 200 * 15; ++t)
    lv.splits.push_back({static_cast<std::uint16_t>(t % 400), static_cast<std::uint16_t>(t % 399),
                         static_cast<float>(t % 7) - 3.0f});
  lv.set_leaves(std::vector<float>(200 * 16, 0.001f));
  model->opening_tree_raise = 1.0;
  model->check();
  vision::DetectorConfig cfg = vision::DetectorConfig::defaults();
  cfg.align_model = model;
  vision::Detector det(cfg);
  const auto imgs = frames();
  det.detect(io::view_of(imgs[0]));  // warm-up
  int read = 0;
  const long before = g_allocs.load();
  for (int round = 0; round < 3; ++round)
    for (const cv::Mat& m : imgs) read += std::isfinite(det.detect(io::view_of(m)).opening);
  EXPECT_EQ(g_allocs.load() - before, 0);
  EXPECT_GT(read, 0);  // the trees ran
}

// A stream: tracked frames, a face kept on the tracking bar (the find bar raised over what the
// face scores), a track lost to a frame without a face and searched afresh. None allocates.
TEST(Allocation, TrackedFramesAndAFaceKeptOnTheTrackingBarAllocateNothingOnceWarm) {
  io::SyntheticFaceParams p;
  p.mouth_open = 0.6;
  const cv::Mat face = io::render_synthetic_face(p).bgr;
  const cv::Mat empty(480, 640, CV_8UC3, cv::Scalar(0, 0, 0));
  vision::Detector first(vision::DetectorConfig::defaults());
  vision::DetectionResult r;
  first.detect(io::view_of(face), r);
  ASSERT_TRUE(r.shape_found);
  const vision::FaceTrack seen = vision::next_track(r, vision::FaceTrack{});
  first.detect(io::view_of(face), seen, r);
  ASSERT_TRUE(r.tracked);
  vision::DetectorConfig c = vision::DetectorConfig::defaults();
  c.align_face_margin = r.face_score - vision::AlignModel::builtin().face_threshold + 0.3;
  c.track_keep_margin = -0.6;
  c.track_keep_frames = 2;
  vision::Detector raised(c);
  for (vision::Detector* det : {&first, &raised}) {
    // Warm: every path once.
    vision::FaceTrack t = seen;
    for (const cv::Mat* m : {&face, &face, &face, &empty, &face}) {
      det->detect(io::view_of(*m), t, r);
      t = vision::next_track(r, t);
    }
    int tracked = 0, weak = 0, lost = 0;
    const long before = g_allocs.load();
    for (int round = 0; round < 3; ++round) {
      t = seen;
      for (const cv::Mat* m : {&face, &face, &face, &empty, &face}) {
        det->detect(io::view_of(*m), t, r);
        tracked += r.tracked;
        weak += r.kept_weak;
        lost += !r.shape_found;
        t = vision::next_track(r, t);
      }
    }
    EXPECT_EQ(g_allocs.load() - before, 0) << (det == &first ? "find bar" : "raised find bar");
    EXPECT_GT(tracked, 0);
    EXPECT_GT(lost, 0);
    // The raised bar: two frames a round kept, the third searched afresh and refused.
    EXPECT_EQ(weak, det == &first ? 0 : 6);
  }
}

TEST(Allocation, ReserveMakesEvenTheFirstFrameAllocationFree) {
  const auto imgs = frames();
  for (vision::DetectorConfig c : {vision::DetectorConfig::defaults(), test::blob_defaults()}) {
    c.normalise_exposure = true;
    vision::Detector det(c);
    det.reserve(640, 480);
    const long before = g_allocs.load();
    for (const cv::Mat& m : imgs) det.detect(io::view_of(m));
    EXPECT_EQ(g_allocs.load() - before, 0) << "learned_alignment " << c.learned_alignment;
  }
}

TEST(Allocation, EveryOptionalRobustnessStepAllocatesNothingOnceWarm) {
  const auto imgs = frames();
  // The blob pipeline's optional steps (they do nothing under the learned alignment).
  vision::DetectorConfig c = test::blob_defaults();
  c.face_candidates = vision::kMaxFaceCandidates;
  c.face_requires_nostrils = true;
  c.face_centre_weight = 2.0;
  c.skin_sum_min_frac = 0.2;
  c.mouth_t_quantile = 0.1;
  c.mouth_open_aspect = 0.3;
  vision::Detector det(c);
  det.detect(io::view_of(imgs[0]));
  const long before = g_allocs.load();
  int faces = 0;
  for (int round = 0; round < 3; ++round)
    for (const cv::Mat& m : imgs) faces += det.detect(io::view_of(m)).face_found;
  EXPECT_EQ(g_allocs.load() - before, 0);
  EXPECT_GT(faces, 0);
  c.nostril_local_ratio = 0.0;
  c.nostril_t_quantile = 0.05;  // the quantile threshold path
  vision::Detector q(c);
  q.detect(io::view_of(imgs[0]));
  const long before_q = g_allocs.load();
  for (const cv::Mat& m : imgs) q.detect(io::view_of(m));
  EXPECT_EQ(g_allocs.load() - before_q, 0);
}

}  // namespace
