// Straight-line spoon moves (the approach into the mouth along +y).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

#include "mealassist/arm/trajectory.hpp"
#include "mealassist/common/error.hpp"

namespace mealassist::arm {
namespace {

// Every tick and many points between ticks: the tip is on the line, the spoon parallel to +y,
// counts are the checked ones, joint rates within the limits (analytically and by finite
// differences), the analytic rates agree with finite differences, exact ends, zero end rates.
void check_line(const Arm& arm, const LineTrajectory& tr, const MotionLimits& m) {
  const PlanarPointMm a = tr.start_tip(), b = tr.goal_tip();
  const double len = std::hypot(b.x_mm - a.x_mm, b.y_mm - a.y_mm);
  const double dt = 1.0 / m.rate_hz;
  const int count = tr.sample_count();
  ASSERT_GE(count, 2);
  ASSERT_GE(tr.duration_s(), m.min_duration_s);
  const TrajectorySample first = tr.sample_at(0), last = tr.sample_at(count - 1);
  const JointTarget ta = arm.solve_planar(a), tb = arm.solve_planar(b);
  for (int i = 0; i < kJointCount; ++i) {
    const auto j = static_cast<std::size_t>(i);
    ASSERT_EQ(first.angles[i], ta.angles[i]);
    ASSERT_EQ(last.angles[i], tb.angles[i]);
    ASSERT_EQ(first.velocity_rad_s[j], 0.0);
    ASSERT_EQ(last.velocity_rad_s[j], 0.0);
  }
  ASSERT_EQ(first.counts, ta.counts);
  ASSERT_EQ(last.counts, tb.counts);
  TrajectorySample prev2 = first, prev = first;
  for (int k = 0; k < count; ++k) {
    const TrajectorySample s = tr.sample_at(k);
    ASSERT_EQ(s.reason, Refusal::none) << k;
    const ArmPose p = arm.forward(s.angles);
    const PlanarPointMm want = tr.tip_at(s.t_s);
    ASSERT_NEAR(p.tip.x_mm, want.x_mm, 1e-6);
    ASSERT_NEAR(p.tip.y_mm, want.y_mm, 1e-6);
    // On the segment: distance from the line ~ 0.
    const double cross =
        ((b.x_mm - a.x_mm) * (p.tip.y_mm - a.y_mm) - (b.y_mm - a.y_mm) * (p.tip.x_mm - a.x_mm)) /
        std::max(len, 1e-12);
    ASSERT_NEAR(len > 0 ? cross : 0.0, 0.0, 1e-6);
    ASSERT_NEAR(std::remainder(p.tool_angle_rad - kPi / 2, 2 * kPi), 0.0, 1e-9);
    const JointTarget chk = arm.check(s.angles);
    ASSERT_TRUE(chk.ok()) << k;
    ASSERT_EQ(chk.counts, s.counts);
    for (int i = 0; i < kJointCount; ++i) {
      const auto j = static_cast<std::size_t>(i);
      ASSERT_LE(std::fabs(s.velocity_rad_s[j]), m.max_velocity_rad_s[j]) << k;
      ASSERT_LE(std::fabs(s.acceleration_rad_s2[j]), m.max_acceleration_rad_s2[j]) << k;
      if (k > 0) {
        ASSERT_LE(std::fabs(s.angles[i] - prev.angles[i]) / dt, m.max_velocity_rad_s[j]);
      }
      if (k > 1) {
        const double acc = (s.angles[i] - 2 * prev.angles[i] + prev2.angles[i]) / (dt * dt);
        ASSERT_LE(std::fabs(acc), m.max_acceleration_rad_s2[j] * (1 + 1e-6));
      }
    }
    prev2 = prev;
    prev = s;
  }
  // Analytic rates = numerical derivatives of the sampled angles (central differences).
  const double h = 1e-5;
  for (int k = 1; k < 50; ++k) {
    const double t = tr.duration_s() * k / 50.0;
    const TrajectorySample s = tr.sample(t), sp = tr.sample(t + h), sm = tr.sample(t - h);
    for (int i = 0; i < kJointCount; ++i) {
      const auto j = static_cast<std::size_t>(i);
      ASSERT_LE(std::fabs(s.velocity_rad_s[j]), m.max_velocity_rad_s[j]);
      ASSERT_LE(std::fabs(s.acceleration_rad_s2[j]), m.max_acceleration_rad_s2[j]);
      const double v = (sp.angles[i] - sm.angles[i]) / (2 * h);
      const double acc = (sp.angles[i] - 2 * s.angles[i] + sm.angles[i]) / (h * h);
      ASSERT_NEAR(s.velocity_rad_s[j], v, 1e-5 + 1e-5 * std::fabs(v));
      ASSERT_NEAR(s.acceleration_rad_s2[j], acc, 2e-2 + 1e-3 * std::fabs(acc));
    }
  }
}

TEST(LineTrajectory, SpoonEntersStraightAlongYIntoTheMouth) {
  const Arm arm;
  const MotionLimits m;
  const LinePlan plan = plan_line_move(arm, {-5.0, 170.0}, {-5.0, 200.0}, m);
  ASSERT_TRUE(plan.ok()) << to_string(plan.reason);
  check_line(arm, plan.trajectory, m);
  for (int k = 0; k < plan.trajectory.sample_count(); ++k) {
    const ArmPose p = arm.forward(plan.trajectory.sample_at(k).angles);
    ASSERT_NEAR(p.tip.x_mm, -5.0, 1e-6);
  }
}

TEST(LineTrajectory, RandomLinesEitherPassEveryCheckOrSayWhereTheyFail) {
  const Arm arm;
  MotionLimits m;
  m.max_velocity_rad_s = {2.38, 1.5, 3.0};
  m.max_acceleration_rad_s2 = {11.9, 6.0, 20.0};
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> x(-120.0, 120.0), y(60.0, 219.0);
  int planned = 0, refused = 0;
  while (planned < 60 || refused < 20) {
    const PlanarPointMm a{x(rng), y(rng)}, b{x(rng), y(rng)};
    if (!arm.solve_planar(a).ok() || !arm.solve_planar(b).ok()) continue;
    const LinePlan plan = plan_line_move(arm, a, b, m);
    if (plan.ok()) {
      if (planned < 60) check_line(arm, plan.trajectory, m);
      ++planned;
      continue;
    }
    ++refused;
    ASSERT_GT(plan.at_fraction, 0.0);
    ASSERT_LT(plan.at_fraction, 1.0);
    const PlanarPointMm bad{(1 - plan.at_fraction) * a.x_mm + plan.at_fraction * b.x_mm,
                            (1 - plan.at_fraction) * a.y_mm + plan.at_fraction * b.y_mm};
    const JointTarget t = arm.solve_planar(bad);
    if (plan.reason == Refusal::singular) {
      ASSERT_LT(std::fabs(std::sin(t.angles[1])), 1e-3);
    } else {
      ASSERT_EQ(t.reason, plan.reason);
      ASSERT_EQ(t.joint, plan.joint);
    }
  }
}

TEST(LineTrajectory, RefusesALineThatLeavesTheSafeRegionMidway) {
  const Arm arm;
  // Both ends are fine, but the chord passes too close to the base: joint 2 would need more
  // than the safe counts allow.
  const PlanarPointMm a{37.5, 149.95}, b{-61.44, 128.02};
  ASSERT_TRUE(arm.solve_planar(a).ok());
  ASSERT_TRUE(arm.solve_planar(b).ok());
  const LinePlan plan = plan_line_move(arm, a, b);
  EXPECT_EQ(plan.reason, Refusal::outside_safe_counts);
  EXPECT_EQ(plan.joint, 2);
  EXPECT_GT(plan.at_fraction, 0.0);
  EXPECT_LT(plan.at_fraction, 1.0);
  EXPECT_EQ(plan.trajectory.sample_count(), 0);
}

TEST(LineTrajectory, RefusesALineIntoTheStretchedPose) {
  const Arm arm;
  const LinePlan plan = plan_line_move(arm, {0.0, 200.0}, {0.0, 220.0});
  EXPECT_EQ(plan.reason, Refusal::singular);
  EXPECT_DOUBLE_EQ(plan.at_fraction, 1.0);
}

TEST(LineTrajectory, RefusesUnreachableEnds) {
  const Arm arm;
  LinePlan plan = plan_line_move(arm, {0.0, 200.0}, {0.0, 240.0});
  EXPECT_EQ(plan.reason, Refusal::too_far);
  EXPECT_DOUBLE_EQ(plan.at_fraction, 1.0);
  plan = plan_line_move(arm, {NAN, 200.0}, {0.0, 200.0});
  EXPECT_EQ(plan.reason, Refusal::non_finite);
  EXPECT_DOUBLE_EQ(plan.at_fraction, 0.0);
}

TEST(LineTrajectory, BadCheckStepIsAConfigError) {
  const Arm arm;
  EXPECT_THROW(plan_line_move(arm, {0.0, 180.0}, {0.0, 200.0}, MotionLimits{}, 0.0), ConfigError);
  EXPECT_THROW(plan_line_move(arm, {0.0, 180.0}, {0.0, 200.0}, MotionLimits{}, 50.0), ConfigError);
}

}  // namespace
}  // namespace mealassist::arm
