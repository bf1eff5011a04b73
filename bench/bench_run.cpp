// Frame pair to servo command: the work `mealassist run` does for every pair, on pairs rendered
// by the synthetic scene's normal meal (rendering not timed). Target: <= 1 ms median on one
// core. Run: build/bench/mealassist_bench_run
#include <benchmark/benchmark.h>

#include <vector>

#include "mealassist/app/run_config.hpp"
#include "mealassist/control/controller.hpp"
#include "mealassist/control/motion.hpp"
#include "mealassist/control/observer.hpp"
#include "mealassist/io/image_file.hpp"
#include "mealassist/io/stereo_source.hpp"
#include "mealassist/stereo/model.hpp"
#include "mealassist/vision/detector.hpp"

namespace ma = mealassist;

namespace {

// Consecutive pairs of the first 16 s of the meal scene at 15 fps.
constexpr int kPairs = 240;

std::vector<ma::io::StereoFrame> meal_pairs(int n) {
  ma::io::SceneSource src(ma::io::builtin_scene_script("meal"), {}, 30.0);
  std::vector<ma::io::StereoFrame> out;
  ma::io::StereoFrame f;
  int k = 0;
  while (static_cast<int>(out.size()) < n && src.next(f))
    if (k++ % 2 == 0) {  // every second frame (15 fps) from the start: closed, open, moving
      out.push_back(f);
      out.back().left = f.left.clone();  // the source renders into the same buffers
      out.back().right = f.right.clone();
    }
  return out;
}

void BM_FramePairToServoCommand(benchmark::State& state) {
  const auto pairs = meal_pairs(kPairs);
  const ma::app::RunConfig c = ma::app::default_run_config();
  const ma::arm::Arm arm(c.arm);
  const auto model =
      ma::stereo::make_model(ma::stereo::ModelKind::kPinhole, ma::stereo::thesis_hardware());
  ma::vision::Detector left(ma::vision::DetectorConfig::defaults()),
      right(ma::vision::DetectorConfig::defaults());
  ma::control::Observer observer(c.perception);
  ma::control::Controller controller(c.controller, arm);
  ma::control::MotionExecutor exec(arm, c.motion, arm.solve_planar(c.motion.home_tip_mm).angles);
  std::size_t i = 0;
  double t = 0.0;
  ma::control::Input start;
  start.command = ma::control::Command::start;
  controller.step(start);
  ma::vision::FaceTrack tl, tr;  // as `mealassist run` keeps them
  ma::vision::DetectionResult dl, dr;
  for (auto _ : state) {
    const auto& f = pairs[i++ % pairs.size()];
    t += 1.0 / 30.0;
    left.detect(ma::io::view_of(f.left), tl, dl);
    tl = ma::vision::next_track(dl, tl);
    auto fl = ma::control::features_of(dl);
    const auto lv = ma::io::view_of(f.left), rv = ma::io::view_of(f.right);
    fl.image = &lv;
    right.detect(ma::io::view_of(f.right), tr, dr);
    tr = ma::vision::next_track(dr, tr);
    auto fr = ma::control::features_of(dr);
    fr.image = &rv;
    const auto po = observer.update(t, fl, fr, *model);
    ma::control::Input in;
    in.t_s = t;
    in.has_frame = true;
    in.frame = po.obs;
    in.motion = exec.status();
    const auto out = controller.step(in);
    if (out.new_goal) exec.start(out.goal, t);
    benchmark::DoNotOptimize(exec.tick(t));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_FramePairToServoCommand)->Unit(benchmark::kMillisecond)->MinTime(2.0);

// The two detections alone, on the same pairs (the rest of the path is the difference):
// tracked from frame to frame as the run does, and each frame searched afresh.
void BM_BothDetections(benchmark::State& state) {
  const auto pairs = meal_pairs(kPairs);
  ma::vision::Detector left(ma::vision::DetectorConfig::defaults()),
      right(ma::vision::DetectorConfig::defaults());
  ma::vision::FaceTrack tl, tr;
  ma::vision::DetectionResult dl, dr;
  std::size_t i = 0, tracked = 0, n = 0;
  for (auto _ : state) {
    const auto& f = pairs[i++ % pairs.size()];
    left.detect(ma::io::view_of(f.left), tl, dl);
    tl = ma::vision::next_track(dl, tl);
    right.detect(ma::io::view_of(f.right), tr, dr);
    tr = ma::vision::next_track(dr, tr);
    tracked += (dl.tracked ? 1 : 0) + (dr.tracked ? 1 : 0);
    n += 2;
  }
  state.counters["tracked_share"] = n ? static_cast<double>(tracked) / static_cast<double>(n) : 0.0;
}
BENCHMARK(BM_BothDetections)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_BothDetectionsFresh(benchmark::State& state) {
  const auto pairs = meal_pairs(kPairs);
  ma::vision::Detector left(ma::vision::DetectorConfig::defaults()),
      right(ma::vision::DetectorConfig::defaults());
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& f = pairs[i++ % pairs.size()];
    benchmark::DoNotOptimize(left.detect(ma::io::view_of(f.left)).reason);
    benchmark::DoNotOptimize(right.detect(ma::io::view_of(f.right)).reason);
  }
}
BENCHMARK(BM_BothDetectionsFresh)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
