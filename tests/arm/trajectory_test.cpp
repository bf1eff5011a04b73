// Minimum-jerk joint trajectories within speed and acceleration limits.
#include "mealassist/arm/trajectory.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "mealassist/common/error.hpp"

namespace mealassist::arm {
namespace {

const double kNan = std::numeric_limits<double>::quiet_NaN();

// Random poses the default arm accepts (IK of random tip targets).
std::vector<JointAngles> random_poses(const Arm& arm, std::mt19937_64& rng, int n) {
  std::uniform_real_distribution<double> x(-140.0, 140.0), y(-60.0, 222.0);
  std::vector<JointAngles> out;
  while (static_cast<int>(out.size()) < n) {
    const JointTarget t = arm.solve_planar({x(rng), y(rng)});
    if (t.ok()) out.push_back(t.angles);
  }
  return out;
}

TEST(MotionLimits, DefaultsAreTheDeratedKrs6003Speed) {
  const MotionLimits m;
  EXPECT_NEAR(kKrsNoLoadSpeedRadS, 4.760, 0.001);  // 60 deg in 0.22 s
  for (int i = 0; i < kJointCount; ++i) {
    EXPECT_NEAR(m.max_velocity_rad_s[static_cast<std::size_t>(i)], 2.380, 0.001);
    EXPECT_NEAR(m.max_acceleration_rad_s2[static_cast<std::size_t>(i)], 11.90, 0.01);
  }
  EXPECT_DOUBLE_EQ(m.rate_hz, 50.0);
  EXPECT_DOUBLE_EQ(m.min_duration_s, 0.8);
}

TEST(JointTrajectory, ShortMoveTakesTheThesis08Seconds) {
  const Arm arm;
  const JointAngles a = arm.power_on_pose();
  JointAngles b = a;
  b[1] += 0.3;
  b[2] -= 0.3;
  const JointPlan plan = plan_joint_move(arm, a, b);
  ASSERT_TRUE(plan.ok());
  EXPECT_DOUBLE_EQ(plan.trajectory.duration_s(), 0.8);
  EXPECT_EQ(plan.trajectory.sample_count(), 41);  // 50 Hz, both ends included
}

TEST(JointTrajectory, LongMoveStretchesToTheTightestLimit) {
  const Arm arm;
  const JointAngles a{{0.3, 1.5, 0.0}};
  const JointAngles b{{2.8, -1.5, 0.0}};  // joint 2 moves 3.0 rad
  const MotionLimits m;
  const JointPlan plan = plan_joint_move(arm, a, b, m);
  ASSERT_TRUE(plan.ok());
  const double need =
      std::max(1.875 * 3.0 / m.max_velocity_rad_s[1],
               std::sqrt(10.0 / std::sqrt(3.0) * 3.0 / m.max_acceleration_rad_s2[1]));
  EXPECT_GE(plan.trajectory.duration_s(), need);
  EXPECT_LT(plan.trajectory.duration_s(), need + 1.0 / m.rate_hz + 1e-12);
  // Tight, not merely safe: the peak speed of joint 2 is within one tick's rounding of the limit.
  double peak = 0.0;
  for (int k = 0; k <= 2000; ++k) {
    const double t = plan.trajectory.duration_s() * k / 2000.0;
    peak = std::max(peak, std::fabs(plan.trajectory.sample(t).velocity_rad_s[1]));
  }
  EXPECT_GT(peak, 0.97 * m.max_velocity_rad_s[1]);
  EXPECT_LE(peak, m.max_velocity_rad_s[1]);
}

// Seeded random start/goal pairs, checked tick by tick and between ticks: limits never exceeded
// (analytically and by finite differences), exact ends, zero velocity and acceleration at the
// ends, every sample inside the joint limits and the safe counts, counts never overshoot.
void check_random_moves(const MotionLimits& m, std::uint64_t seed) {
  const Arm arm;
  std::mt19937_64 rng(seed);
  const std::vector<JointAngles> poses = random_poses(arm, rng, 401);
  const double tol = 1e-9;
  for (std::size_t n = 0; n + 1 < poses.size(); ++n) {
    const JointAngles& a = poses[n];
    const JointAngles& b = poses[n + 1];
    const JointPlan plan = plan_joint_move(arm, a, b, m);
    ASSERT_TRUE(plan.ok()) << n;
    const JointTrajectory& tr = plan.trajectory;
    ASSERT_GE(tr.duration_s(), m.min_duration_s);
    const int count = tr.sample_count();
    ASSERT_EQ(count, static_cast<int>(std::lround(tr.duration_s() * 50.0)) + 1);
    const TrajectorySample first = tr.sample_at(0);
    const TrajectorySample last = tr.sample_at(count - 1);
    for (int i = 0; i < kJointCount; ++i) {
      const auto j = static_cast<std::size_t>(i);
      ASSERT_EQ(first.angles[i], a[i]);  // exactly
      ASSERT_EQ(last.angles[i], b[i]);
      ASSERT_EQ(first.velocity_rad_s[j], 0.0);
      ASSERT_EQ(last.velocity_rad_s[j], 0.0);
      ASSERT_EQ(first.acceleration_rad_s2[j], 0.0);
      ASSERT_EQ(last.acceleration_rad_s2[j], 0.0);
    }
    ASSERT_EQ(first.counts, arm.check(a).counts);
    ASSERT_EQ(last.counts, arm.check(b).counts);
    const double dt = 1.0 / 50.0;
    TrajectorySample prev2 = first, prev = first;
    for (int k = 0; k < count; ++k) {
      const TrajectorySample s = tr.sample_at(k);
      ASSERT_NEAR(s.t_s, k * dt, 1e-12);
      const JointTarget chk = arm.check(s.angles);
      ASSERT_TRUE(chk.ok()) << n << " tick " << k << " " << to_string(chk.reason);
      ASSERT_EQ(chk.counts, s.counts);
      for (int i = 0; i < kJointCount; ++i) {
        const auto j = static_cast<std::size_t>(i);
        ASSERT_LE(std::fabs(s.velocity_rad_s[j]), m.max_velocity_rad_s[j] * (1 + tol));
        ASSERT_LE(std::fabs(s.acceleration_rad_s2[j]), m.max_acceleration_rad_s2[j] * (1 + tol));
        // Counts move monotonically from start to goal (no overshoot).
        if (k > 0) {
          const int dir = (b[i] > a[i]) - (b[i] < a[i]);
          const int step = s.counts[i] - prev.counts[i];
          ASSERT_GE(step * arm.config().servos[j].sign * dir, 0) << n << " joint " << i + 1;
          ASSERT_LE(std::fabs(s.angles[i] - prev.angles[i]) / dt,
                    m.max_velocity_rad_s[j] * (1 + tol));
        }
        if (k > 1) {
          const double acc = (s.angles[i] - 2 * prev.angles[i] + prev2.angles[i]) / (dt * dt);
          ASSERT_LE(std::fabs(acc), m.max_acceleration_rad_s2[j] * (1 + 1e-6));
        }
      }
      prev2 = prev;
      prev = s;
    }
    // Between ticks too (the peaks need not fall on a tick).
    for (int k = 0; k <= 200; ++k) {
      const TrajectorySample s = tr.sample(tr.duration_s() * k / 200.0);
      for (int i = 0; i < kJointCount; ++i) {
        const auto j = static_cast<std::size_t>(i);
        ASSERT_LE(std::fabs(s.velocity_rad_s[j]), m.max_velocity_rad_s[j] * (1 + tol));
        ASSERT_LE(std::fabs(s.acceleration_rad_s2[j]), m.max_acceleration_rad_s2[j] * (1 + tol));
      }
    }
  }
}

TEST(JointTrajectory, RandomMovesNeverExceedASpeedLimit) {
  MotionLimits m;
  m.max_velocity_rad_s = {2.38, 1.5, 3.0};  // different per joint, to catch index mix-ups
  m.max_acceleration_rad_s2 = {11.9, 6.0, 20.0};
  check_random_moves(m, 424242);
}

TEST(JointTrajectory, RandomMovesNeverExceedAnAccelerationLimit) {
  MotionLimits m;  // low accelerations and no minimum duration: acceleration is what binds
  m.min_duration_s = 0.0;
  m.max_velocity_rad_s = {6.0, 5.0, 8.0};
  m.max_acceleration_rad_s2 = {2.0, 1.0, 4.0};
  check_random_moves(m, 777);
}

TEST(JointTrajectory, AccelerationBoundIsTight) {
  const Arm arm;
  MotionLimits m;
  m.min_duration_s = 0.0;
  m.max_acceleration_rad_s2 = {1.0, 1.0, 1.0};
  const JointPlan plan =
      plan_joint_move(arm, JointAngles{{1.0, 0.2, 0.0}}, JointAngles{{1.0, 1.2, 0.0}}, m);
  ASSERT_TRUE(plan.ok());
  double peak = 0.0;
  for (int k = 0; k <= 4000; ++k) {
    const double t = plan.trajectory.duration_s() * k / 4000.0;
    peak = std::max(peak, std::fabs(plan.trajectory.sample(t).acceleration_rad_s2[1]));
  }
  EXPECT_GT(peak, 0.97);
  EXPECT_LE(peak, 1.0);
}

TEST(JointTrajectory, SampleIsAPureFunctionOfTimeAndClampsOutsideTheMove) {
  const Arm arm;
  const JointAngles a = arm.power_on_pose();
  const JointAngles b = arm.solve_planar({-30.0, 190.0}).angles;
  const JointPlan plan = plan_joint_move(arm, a, b);
  ASSERT_TRUE(plan.ok());
  const JointTrajectory& tr = plan.trajectory;
  const TrajectorySample s1 = tr.sample(0.37);
  const TrajectorySample s2 = tr.sample(0.37);
  for (int i = 0; i < kJointCount; ++i) EXPECT_EQ(s1.angles[i], s2.angles[i]);
  EXPECT_EQ(tr.sample(-5.0).angles[0], a[0]);
  EXPECT_EQ(tr.sample(kNan).angles[1], a[1]);
  EXPECT_EQ(tr.sample(1e9).angles[2], b[2]);
  EXPECT_EQ(tr.sample(1e9).t_s, tr.duration_s());
  EXPECT_EQ(tr.sample_at(-3).t_s, 0.0);
  EXPECT_EQ(tr.sample_at(100000).angles[0], b[0]);
  // Halfway in time is halfway in angle (minimum-jerk is symmetric).
  const TrajectorySample mid = tr.sample(tr.duration_s() / 2);
  EXPECT_NEAR(mid.angles[0], (a[0] + b[0]) / 2, 1e-12);
}

TEST(JointTrajectory, EmptyTrajectoryHasNoSamples) {
  const JointTrajectory tr;
  EXPECT_EQ(tr.sample_count(), 0);
  EXPECT_EQ(tr.duration_s(), 0.0);
}

TEST(JointTrajectory, RefusesUncheckedEndsAndSaysWhichEnd) {
  const Arm arm;
  const JointAngles ok = arm.power_on_pose();
  JointPlan p = plan_joint_move(arm, ok, JointAngles{{1.0, 2.6, 0.0}});
  EXPECT_EQ(p.reason, Refusal::joint_limit);
  EXPECT_EQ(p.joint, 2);
  EXPECT_TRUE(p.at_goal);
  EXPECT_EQ(p.trajectory.sample_count(), 0);
  p = plan_joint_move(arm, JointAngles{{kNan, 0.0, 0.0}}, ok);
  EXPECT_EQ(p.reason, Refusal::non_finite);
  EXPECT_FALSE(p.at_goal);
  ArmConfig narrow;
  narrow.safe_counts = {7000, 8000};
  const Arm tight(narrow);
  p = plan_joint_move(tight, ok, JointAngles{{kPi / 2, 0.0, 0.5}});  // s3 = 7500 + 849
  EXPECT_EQ(p.reason, Refusal::outside_safe_counts);
  EXPECT_EQ(p.joint, 3);
}

TEST(JointTrajectory, ZeroLengthMoveHoldsThePose) {
  const Arm arm;
  const JointAngles a = arm.power_on_pose();
  const JointPlan plan = plan_joint_move(arm, a, a);
  ASSERT_TRUE(plan.ok());
  EXPECT_DOUBLE_EQ(plan.trajectory.duration_s(), 0.8);
  for (int k = 0; k < plan.trajectory.sample_count(); ++k) {
    EXPECT_EQ(plan.trajectory.sample_at(k).counts, (ServoCounts{{7500, 7500, 7500}}));
  }
}

TEST(MotionLimits, BadLimitsAreRejected) {
  const Arm arm;
  const JointAngles a = arm.power_on_pose();
  auto rejects = [&](auto breaks) {
    MotionLimits m;
    breaks(m);
    EXPECT_THROW(validate(m), ConfigError);
    EXPECT_THROW(plan_joint_move(arm, a, a, m), ConfigError);
  };
  rejects([](MotionLimits& m) { m.max_velocity_rad_s[0] = 0.0; });
  rejects([](MotionLimits& m) { m.max_velocity_rad_s[2] = -1.0; });
  rejects([](MotionLimits& m) { m.max_acceleration_rad_s2[1] = kNan; });
  rejects([](MotionLimits& m) { m.min_duration_s = -0.1; });
  rejects([](MotionLimits& m) { m.rate_hz = 0.0; });
  rejects([](MotionLimits& m) { m.rate_hz = 1e6; });
  EXPECT_NO_THROW(validate(MotionLimits{}));
}

TEST(MotionLimits, AbsurdlySlowLimitsAreAConfigErrorNotAnOverflow) {
  const Arm arm;
  MotionLimits m;
  m.max_velocity_rad_s = {1e-9, 1e-9, 1e-9};
  EXPECT_THROW(plan_joint_move(arm, arm.power_on_pose(), JointAngles{{1.0, 1.0, -0.4}}, m),
               ConfigError);
}

}  // namespace
}  // namespace mealassist::arm
