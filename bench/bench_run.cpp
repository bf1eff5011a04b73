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

std::vector<ma::io::StereoFrame> meal_pairs(int n) {
  ma::io::SceneSource src(ma::io::builtin_scene_script("meal"), {}, 30.0);
  std::vector<ma::io::StereoFrame> out;
  ma::io::StereoFrame f;
  int k = 0;
  while (static_cast<int>(out.size()) < n && src.next(f))
    if (k++ % 20 == 0) {  // spread over the meal: closed, open, moving
      out.push_back(f);
      out.back().left = f.left.clone();  // the source renders into the same buffers
      out.back().right = f.right.clone();
    }
  return out;
}

void BM_FramePairToServoCommand(benchmark::State& state) {
  const auto pairs = meal_pairs(64);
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
  for (auto _ : state) {
    const auto& f = pairs[i++ % pairs.size()];
    t += 1.0 / 30.0;
    const auto& dl = left.detect(ma::io::view_of(f.left));
    auto fl = ma::control::features_of(dl);
    const auto lv = ma::io::view_of(f.left), rv = ma::io::view_of(f.right);
    fl.image = &lv;
    const auto& dr = right.detect(ma::io::view_of(f.right));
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

// The two detections alone, on the same pairs (the rest of the path is the difference).
void BM_BothDetections(benchmark::State& state) {
  const auto pairs = meal_pairs(64);
  ma::vision::Detector left(ma::vision::DetectorConfig::defaults()),
      right(ma::vision::DetectorConfig::defaults());
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& f = pairs[i++ % pairs.size()];
    benchmark::DoNotOptimize(left.detect(ma::io::view_of(f.left)).reason);
    benchmark::DoNotOptimize(right.detect(ma::io::view_of(f.right)).reason);
  }
}
BENCHMARK(BM_BothDetections)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
