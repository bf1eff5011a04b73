// Replanning from a moving state (the mouth moved, or the controller retracts mid-move).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "mealassist/arm/trajectory.hpp"

namespace mealassist::arm {
namespace {

JointState state_of(const TrajectorySample& s) {
  return JointState{s.angles, s.velocity_rad_s, s.acceleration_rad_s2};
}

// Dense check of a replanned move: starts exactly in the given state, ends at rest exactly on
// the goal, never exceeds a rate limit, stays inside joint limits and safe counts everywhere.
void check_move(const Arm& arm, const JointTrajectory& tr, const JointState& from,
                const JointAngles& goal, const MotionLimits& m) {
  const TrajectorySample s0 = tr.sample(0.0);
  const TrajectorySample s1 = tr.sample(tr.duration_s());
  for (int i = 0; i < kJointCount; ++i) {
    const auto j = static_cast<std::size_t>(i);
    ASSERT_EQ(s0.angles[i], from.angles[i]);
    ASSERT_EQ(s0.velocity_rad_s[j], from.velocity_rad_s[j]);
    ASSERT_EQ(s0.acceleration_rad_s2[j], from.acceleration_rad_s2[j]);
    ASSERT_EQ(s1.angles[i], goal[i]);
    ASSERT_EQ(s1.velocity_rad_s[j], 0.0);
    ASSERT_EQ(s1.acceleration_rad_s2[j], 0.0);
  }
  // The polynomial's own values just before the end agree with the exact end (continuity).
  const TrajectorySample near_end = tr.sample(tr.duration_s() * (1 - 1e-9));
  for (int i = 0; i < kJointCount; ++i) ASSERT_NEAR(near_end.angles[i], goal[i], 1e-7);
  const double dt = 1.0 / m.rate_hz;
  for (int k = 0; k <= 4000; ++k) {
    const TrajectorySample s = tr.sample(tr.duration_s() * k / 4000.0);
    const JointTarget chk = arm.check(s.angles);
    ASSERT_TRUE(chk.ok()) << to_string(chk.reason) << " joint " << chk.joint << " k " << k;
    for (int i = 0; i < kJointCount; ++i) {
      const auto j = static_cast<std::size_t>(i);
      ASSERT_LE(std::fabs(s.velocity_rad_s[j]), m.max_velocity_rad_s[j] * (1 + 1e-9));
      ASSERT_LE(std::fabs(s.acceleration_rad_s2[j]), m.max_acceleration_rad_s2[j] * (1 + 1e-9));
    }
  }
  for (int k = 0; k < tr.sample_count(); ++k) {
    const TrajectorySample s = tr.sample_at(k);
    ASSERT_NEAR(s.t_s, k * dt, 1e-12);
    ASSERT_EQ(arm.check(s.angles).counts, s.counts);
  }
}

TEST(Replan, MouthMovedMidApproachContinuesWithoutAJump) {
  const Arm arm;
  const MotionLimits m;
  const JointPlan first =
      plan_joint_move(arm, arm.power_on_pose(), arm.solve_planar({-10.0, 195.0}).angles, m);
  ASSERT_TRUE(first.ok());
  const TrajectorySample now = first.trajectory.sample(0.31);
  const JointAngles new_goal = arm.solve_planar({25.0, 185.0}).angles;
  const JointPlan re = plan_joint_move(arm, state_of(now), new_goal, m);
  ASSERT_TRUE(re.ok()) << to_string(re.reason);
  check_move(arm, re.trajectory, state_of(now), new_goal, m);
}

TEST(Replan, RetractHomeFromFullSpeed) {
  const Arm arm;
  const MotionLimits m;
  const JointAngles home = arm.power_on_pose();
  const JointPlan in = plan_joint_move(arm, home, arm.solve_planar({30.0, 170.0}).angles, m);
  ASSERT_TRUE(in.ok());
  const TrajectorySample now = in.trajectory.sample(in.trajectory.duration_s() / 2);  // peak speed
  const JointPlan out = plan_joint_move(arm, state_of(now), home, m);
  ASSERT_TRUE(out.ok()) << to_string(out.reason);
  check_move(arm, out.trajectory, state_of(now), home, m);
}

TEST(Replan, FromRestIsExactlyTheRestToRestPlan) {
  const Arm arm;
  const JointAngles a = arm.power_on_pose();
  const JointAngles b = arm.solve_planar({-30.0, 180.0}).angles;
  const JointPlan p1 = plan_joint_move(arm, a, b);
  const JointPlan p2 = plan_joint_move(arm, JointState{a, {}, {}}, b);
  ASSERT_TRUE(p1.ok());
  ASSERT_TRUE(p2.ok());
  EXPECT_EQ(p1.trajectory.duration_s(), p2.trajectory.duration_s());
  for (int k = 0; k < p1.trajectory.sample_count(); ++k) {
    EXPECT_EQ(p1.trajectory.sample_at(k).counts, p2.trajectory.sample_at(k).counts);
  }
}

TEST(Replan, RandomInterruptionsNeverExceedALimit) {
  const Arm arm;
  MotionLimits m;
  m.max_velocity_rad_s = {2.38, 1.5, 3.0};
  m.max_acceleration_rad_s2 = {11.9, 6.0, 20.0};
  std::mt19937_64 rng(5150);
  std::uniform_real_distribution<double> x(-110.0, 110.0), y(120.0, 215.0), u(0.0, 1.0);
  auto pose = [&]() {
    for (;;) {
      const JointTarget t = arm.solve_planar({x(rng), y(rng)});
      if (t.ok()) return t.angles;
    }
  };
  int planned = 0, refused = 0;
  for (int n = 0; n < 150; ++n) {
    const JointPlan first = plan_joint_move(arm, pose(), pose(), m);
    ASSERT_TRUE(first.ok());
    const TrajectorySample now = first.trajectory.sample(u(rng) * first.trajectory.duration_s());
    const JointAngles goal = pose();
    const JointPlan re = plan_joint_move(arm, state_of(now), goal, m);
    if (!re.ok()) {
      // Only a joint that cannot stop inside its range is a reason here.
      ASSERT_TRUE(re.reason == Refusal::joint_limit || re.reason == Refusal::outside_safe_counts)
          << to_string(re.reason);
      ASSERT_GE(re.joint, 1);
      ++refused;
      continue;
    }
    ++planned;
    check_move(arm, re.trajectory, state_of(now), goal, m);
  }
  EXPECT_GT(planned, 100);
}

TEST(Replan, RefusesWhenAJointCannotStopBeforeItsLimit) {
  const Arm arm;
  const MotionLimits m;
  // Joint 2 at 2.0 rad heading up at 2.3 rad/s: stopping takes v^2 / 2a = 0.22 rad, but the
  // safe counts end at 7500 - 4000 = 3500 counts = 2.06 rad.
  const JointState s{JointAngles{{1.0, 2.0, -0.5}}, {0.0, 2.3, 0.0}, {0.0, 0.0, 0.0}};
  const JointPlan p = plan_joint_move(arm, s, JointAngles{{1.0, 2.0, -0.5}}, m);
  // (short moves overshoot past joint 2's 135 deg limit, longer ones past the safe counts)
  EXPECT_TRUE(p.reason == Refusal::outside_safe_counts || p.reason == Refusal::joint_limit)
      << to_string(p.reason);
  EXPECT_EQ(p.joint, 2);
  EXPECT_EQ(p.trajectory.sample_count(), 0);
  // Slow enough to stop in time (v^2 / 2a = 0.0015 rad < 0.06 rad): accepted.
  const JointState slow{JointAngles{{1.0, 2.0, -0.5}}, {0.0, 0.19, 0.0}, {0.0, 0.0, 0.0}};
  const JointPlan q = plan_joint_move(arm, slow, JointAngles{{1.0, 2.0, -0.5}}, m);
  ASSERT_TRUE(q.ok()) << to_string(q.reason);
  check_move(arm, q.trajectory, slow, JointAngles{{1.0, 2.0, -0.5}}, m);
}

TEST(Replan, AStopSlowsEachJointToRestAsSoonAsTheLimitsAllow) {
  const Arm arm;
  const MotionLimits m;
  // Unaccelerated: each joint slows monotonically, q' = v (1 - tau)^2 (1 + 2 tau), and its
  // peak deceleration 1.5 |v| / T decides T: 1.5 * 1.5 / 11.9 = 0.189 s -> 10 ticks.
  const JointState s{JointAngles{{1.2, 1.0, -0.6}}, {1.0, -1.5, 0.5}, {0.0, 0.0, 0.0}};
  const JointPlan p = plan_stop(arm, s, m);
  ASSERT_TRUE(p.ok()) << to_string(p.reason);
  const double T = p.trajectory.duration_s();
  EXPECT_NEAR(T, 0.2, 1e-12);
  for (int i = 0; i < kJointCount; ++i) {
    EXPECT_NEAR(p.trajectory.goal()[i], s.angles[i] + s.velocity_rad_s[i] * T / 2.0, 1e-12);
  }
  check_move(arm, p.trajectory, s, p.trajectory.goal(), m);
  for (int k = 0; k <= 400; ++k) {
    const TrajectorySample x = p.trajectory.sample(T * k / 400.0);
    for (int i = 0; i < kJointCount; ++i) {
      const auto j = static_cast<std::size_t>(i);
      ASSERT_GE(x.velocity_rad_s[j] * s.velocity_rad_s[j], 0.0) << "joint " << i + 1 << " k " << k;
    }
  }
  // Accelerated too (the state of a move being replaced): still inside every limit.
  const JointPlan first =
      plan_joint_move(arm, arm.power_on_pose(), arm.solve_planar({-10.0, 195.0}).angles, m);
  ASSERT_TRUE(first.ok());
  const JointState mid = state_of(first.trajectory.sample(0.23));
  const JointPlan q = plan_stop(arm, mid, m);
  ASSERT_TRUE(q.ok()) << to_string(q.reason);
  check_move(arm, q.trajectory, mid, q.trajectory.goal(), m);
  // At rest: stopped at once, one tick, where it is.
  const JointState rest{JointAngles{{1.2, 1.0, -0.6}}, {}, {}};
  const JointPlan r = plan_stop(arm, rest, m);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.trajectory.sample_count(), 2);
  EXPECT_EQ(r.trajectory.goal()[1], 1.0);
}

TEST(Replan, AStopIsRefusedWhenAJointCannotStopBeforeItsLimit) {
  const Arm arm;
  const MotionLimits m;
  // Joint 2 at 2.0 rad heading up at 2.3 rad/s: its shortest stop, 0.75 v^2 / a = 0.33 rad,
  // ends past the safe counts (2.06 rad).
  const JointState s{JointAngles{{1.0, 2.0, -0.5}}, {0.0, 2.3, 0.0}, {0.0, 0.0, 0.0}};
  const JointPlan p = plan_stop(arm, s, m);
  EXPECT_TRUE(p.reason == Refusal::outside_safe_counts || p.reason == Refusal::joint_limit)
      << to_string(p.reason);
  EXPECT_EQ(p.joint, 2);
  EXPECT_EQ(p.trajectory.sample_count(), 0);
  const JointState over{JointAngles{{1.0, 1.0, -0.5}}, {0.0, 9.0, 0.0}, {0.0, 0.0, 0.0}};
  EXPECT_EQ(plan_stop(arm, over, m).reason, Refusal::state_over_limit);
}

TEST(Replan, RefusesAStartStateBeyondTheLimits) {
  const Arm arm;
  const JointAngles q = arm.power_on_pose();
  JointPlan p = plan_joint_move(arm, JointState{q, {0.0, 0.0, 5.0}, {}}, q);
  EXPECT_EQ(p.reason, Refusal::state_over_limit);
  EXPECT_EQ(p.joint, 3);
  p = plan_joint_move(arm, JointState{q, {}, {20.0, 0.0, 0.0}}, q);
  EXPECT_EQ(p.reason, Refusal::state_over_limit);
  EXPECT_EQ(p.joint, 1);
  p = plan_joint_move(arm, JointState{q, {0.0, NAN, 0.0}, {}}, q);
  EXPECT_EQ(p.reason, Refusal::non_finite);
  EXPECT_EQ(p.joint, 2);
}

}  // namespace
}  // namespace mealassist::arm
