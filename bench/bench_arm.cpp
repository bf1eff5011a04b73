// Speed of the arm's real-time path. Targets: IK + conversion <= 1 us; one trajectory
// sample <= 0.2 us. Run: build/bench/mealassist_bench_arm
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "mealassist/arm/arm.hpp"
#include "mealassist/arm/trajectory.hpp"

namespace ma = mealassist::arm;

namespace {

constexpr std::size_t kTargets = 1024;  // power of two, cycled

// Reachable camera-frame mouth positions (seeded), so every call does the full work.
std::vector<mealassist::CameraPointMm> camera_targets(const ma::Arm& arm) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> x(-80.0, 80.0), y(-8.0, 8.0), z(460.0, 565.0);
  std::vector<mealassist::CameraPointMm> out;
  while (out.size() < kTargets) {
    const mealassist::CameraPointMm p{x(rng), y(rng), z(rng)};
    if (arm.solve(p).ok()) out.push_back(p);
  }
  return out;
}

void BM_InverseKinematicsOnly(benchmark::State& state) {
  const ma::Arm arm;
  std::vector<ma::PlanarPointMm> tips;
  for (const auto& c : camera_targets(arm)) {
    const auto a = arm.config().camera_to_arm.apply(c);
    tips.push_back({a.x_mm, a.y_mm});
  }
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        ma::inverse_kinematics(arm.config().links, tips[i++ & (kTargets - 1)], arm.config().elbow));
  }
}
BENCHMARK(BM_InverseKinematicsOnly);

// The full check: camera -> arm transform, plane, IK, joint limits, counts in the safe range.
void BM_SolveCameraTargetToCounts(benchmark::State& state) {
  const ma::Arm arm;
  const std::vector<mealassist::CameraPointMm> targets = camera_targets(arm);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(arm.solve(targets[i++ & (kTargets - 1)]));
  }
}
BENCHMARK(BM_SolveCameraTargetToCounts);

// One command tick of a planned trajectory at kTargets times spread over its duration.
template <class Trajectory>
void sample_over_duration(benchmark::State& state, const Trajectory& trajectory) {
  const double T = trajectory.duration_s();
  std::vector<double> times(kTargets);
  for (std::size_t k = 0; k < kTargets; ++k) times[k] = T * static_cast<double>(k) / kTargets;
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(trajectory.sample(times[i++ & (kTargets - 1)]));
  }
}

// One command tick: angles, velocities, accelerations and servo counts at time t.
void BM_TrajectorySample(benchmark::State& state) {
  const ma::Arm arm;
  const ma::JointAngles goal = arm.solve(mealassist::CameraPointMm{10.0, 0.0, 540.0}).angles;
  sample_over_duration(state, ma::plan_joint_move(arm, arm.power_on_pose(), goal).trajectory);
}
BENCHMARK(BM_TrajectorySample);

// One tick of the straight approach into the mouth (IK + checks + Jacobian rates every sample).
void BM_LineTrajectorySample(benchmark::State& state) {
  const ma::Arm arm;
  sample_over_duration(state, ma::plan_line_move(arm, {-5.0, 170.0}, {-5.0, 200.0}).trajectory);
}
BENCHMARK(BM_LineTrajectorySample);

void BM_PlanJointMove(benchmark::State& state) {
  const ma::Arm arm;
  const ma::JointAngles start = arm.power_on_pose();
  std::vector<ma::JointAngles> goals;
  for (const auto& c : camera_targets(arm)) goals.push_back(arm.solve(c).angles);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(ma::plan_joint_move(arm, start, goals[i++ & (kTargets - 1)]));
  }
}
BENCHMARK(BM_PlanJointMove);

// Replanning mid-move toward a new goal (exact peak search over the tick grid).
void BM_ReplanFromMovingState(benchmark::State& state) {
  const ma::Arm arm;
  const ma::JointPlan first =
      ma::plan_joint_move(arm, arm.power_on_pose(), arm.solve_planar({-10.0, 195.0}).angles);
  const ma::TrajectorySample now = first.trajectory.sample(0.31);
  const ma::JointState from{now.angles, now.velocity_rad_s, now.acceleration_rad_s2};
  const ma::JointAngles goal = arm.solve_planar({25.0, 185.0}).angles;
  for (auto _ : state) {
    benchmark::DoNotOptimize(ma::plan_joint_move(arm, from, goal));
  }
}
BENCHMARK(BM_ReplanFromMovingState);

}  // namespace

BENCHMARK_MAIN();
