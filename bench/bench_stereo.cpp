// One stereo triangulation (two pixels in, a 3D point with residuals out) per model, on the
// thesis hardware; a ring of 1024 precomputed correspondences over the field of view.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "mealassist/stereo/model.hpp"

namespace {

using namespace mealassist::stereo;

struct Pairs {
  std::vector<PixelPoint> left, right;
};

Pairs make_pairs(const StereoModel& m) {
  Pairs p;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0), zd(300.0, 1000.0);
  while (p.left.size() < 1024) {
    const double z = zd(rng);
    const StereoProjection pr = m.project({u(rng) * 0.3 * z, u(rng) * 0.3 * z, z});
    if (pr.left.x_px < 0 || pr.left.x_px > 639 || pr.right.x_px < 0 || pr.right.x_px > 639 ||
        pr.left.y_px < 0 || pr.left.y_px > 479 || pr.right.y_px < 0 || pr.right.y_px > 479)
      continue;
    p.left.push_back(pr.left);
    p.right.push_back(pr.right);
  }
  return p;
}

void run(benchmark::State& state, ModelKind kind) {
  const StereoCalibration rig = thesis_hardware();
  const auto model = make_model(kind, rig);
  const Pairs p = make_pairs(*model);
  size_t i = 0;
  for (auto _ : state) {
    const StereoMeasurement m = model->triangulate(p.left[i], p.right[i]);
    benchmark::DoNotOptimize(m);
    i = (i + 1) & 1023;
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_TriangulatePinhole(benchmark::State& s) { run(s, ModelKind::kPinhole); }
void BM_TriangulateAngle(benchmark::State& s) { run(s, ModelKind::kAngle); }
void BM_TriangulateAngleUncorrected(benchmark::State& s) { run(s, ModelKind::kAngleThesis); }

BENCHMARK(BM_TriangulatePinhole);
BENCHMARK(BM_TriangulateAngle);
BENCHMARK(BM_TriangulateAngleUncorrected);

}  // namespace

BENCHMARK_MAIN();
