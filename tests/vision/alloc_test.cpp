// Proves that Detector::detect() allocates nothing per frame once warm. This executable
// replaces the global operator new / delete with counting versions (its own binary, so the
// hook touches no other test).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include "mealassist/io/image_file.hpp"
#include "mealassist/io/synthetic_face.hpp"
#include "mealassist/vision/detector.hpp"

namespace {
std::atomic<long> g_allocs{0};
}  // namespace

void* operator new(std::size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n ? n : 1);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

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

TEST(Allocation, HookCountsAllocations) {
  const long before = g_allocs.load();
  auto* v = new std::vector<int>(100);
  delete v;
  EXPECT_GE(g_allocs.load() - before, 2);
}

TEST(Allocation, DetectAllocatesNothingPerFrameOnceWarm) {
  const auto imgs = frames();
  for (const char* preset : {"thesis", "default"}) {
    vision::Detector det(vision::DetectorConfig::preset(preset));
    det.detect(io::view_of(imgs[0]));  // warm-up: scratch buffers sized for 640 x 480
    vision::DetectionResult out;
    int ok = 0;
    const long before = g_allocs.load();
    for (int round = 0; round < 5; ++round)
      for (const cv::Mat& m : imgs) {
        const vision::DetectionResult& r = det.detect(io::view_of(m));
        ok += r.reason == vision::Reason::ok;
        det.detect(io::view_of(m), out);
      }
    EXPECT_EQ(g_allocs.load() - before, 0) << preset;
    EXPECT_GT(ok, 0) << preset;  // the frames really went through the whole pipeline
  }
}

TEST(Allocation, ReserveMakesEvenTheFirstFrameAllocationFree) {
  const auto imgs = frames();
  vision::DetectorConfig c = vision::DetectorConfig::defaults();
  c.normalise_exposure = true;
  vision::Detector det(c);
  det.reserve(640, 480);
  const long before = g_allocs.load();
  for (const cv::Mat& m : imgs) det.detect(io::view_of(m));
  EXPECT_EQ(g_allocs.load() - before, 0);
}

}  // namespace
