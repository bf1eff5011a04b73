// Joint angle <-> ICS count (thesis 4.12, 4.13 corrected in SPEC 5).
#include "mealassist/arm/servo_map.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "mealassist/arm/arm.hpp"

namespace mealassist::arm {
namespace {

TEST(ServoMap, KappaIsThesisValue) {
  EXPECT_NEAR(kKappaCountsPerRad, 1697.65, 0.005);
  EXPECT_DOUBLE_EQ(kKappaCountsPerRad * 1.5 * kPi, 8000.0);
}

TEST(ServoMap, ThesisMapsFollowCorrectedEquation413) {
  const auto maps = thesis_servo_maps();
  const double k = 8000.0 / (1.5 * kPi);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> th(-2.0, 2.0);
  for (int n = 0; n < 1000; ++n) {
    const double t = th(rng);
    EXPECT_NEAR(counts_exact(maps[0], t), 7500.0 + k * (kPi / 2 - t), 1e-9);
    EXPECT_NEAR(counts_exact(maps[1], t), 7500.0 - k * t, 1e-9);
    EXPECT_NEAR(counts_exact(maps[2], t), 7500.0 + k * t, 1e-9);
  }
}

TEST(ServoMap, AllServosAt7500IsTheStraightPowerOnPose) {
  const Arm arm;
  const JointAngles q = arm.power_on_pose();
  EXPECT_NEAR(q[0], kPi / 2, 1e-15);
  EXPECT_NEAR(q[1], 0.0, 1e-15);
  EXPECT_NEAR(q[2], 0.0, 1e-15);
  const ArmPose p = arm.forward(q);
  EXPECT_NEAR(p.elbow.x_mm, 0.0, 1e-12);
  EXPECT_NEAR(p.wrist.x_mm, 0.0, 1e-12);
  EXPECT_NEAR(p.tip.x_mm, 0.0, 1e-12);
  EXPECT_NEAR(p.tip.y_mm, 69.0 + 66.0 + 85.0, 1e-12);
  // And back: the straight pose is 7500 on every servo.
  const JointTarget t = arm.check(q);
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t.counts, (ServoCounts{{7500, 7500, 7500}}));
}

TEST(ServoMap, ServoTravelEndsAre135DegreesFromCentre) {
  const auto maps = thesis_servo_maps();
  EXPECT_NEAR(angle_from_counts(maps[1], 3500), 0.75 * kPi, 1e-12);  // s2 = 7500 - k theta2
  EXPECT_NEAR(angle_from_counts(maps[1], 11500), -0.75 * kPi, 1e-12);
  EXPECT_NEAR(angle_from_counts(maps[0], 11500), -0.25 * kPi, 1e-12);  // pi/2 - 3pi/4
  EXPECT_NEAR(angle_from_counts(maps[2], 11500), 0.75 * kPi, 1e-12);
}

TEST(ServoMap, EveryIcsCountSurvivesTheRoundTrip) {
  for (const ServoJointMap& m : thesis_servo_maps()) {
    for (int c = kIcsMinCounts; c <= kIcsMaxCounts; ++c) {
      ASSERT_EQ(counts_rounded(m, angle_from_counts(m, c)), c);
    }
  }
}

TEST(ServoMap, AngleRoundTripErrorIsAtMostHalfACount) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> th(-2.0, 2.0);
  for (const ServoJointMap& m : thesis_servo_maps()) {
    for (int n = 0; n < 5000; ++n) {
      const double t = th(rng);
      const double back = angle_from_counts(m, counts_rounded(m, t));
      ASSERT_LE(std::fabs(back - t), 0.5 / kKappaCountsPerRad + 1e-12);
    }
  }
}

TEST(ServoMap, SignAndTrimAreHonoured) {
  const ServoJointMap m{+1, 0.2, 7620.0, 1000.0};
  EXPECT_DOUBLE_EQ(counts_exact(m, 0.2), 7620.0);
  EXPECT_DOUBLE_EQ(counts_exact(m, 0.7), 8120.0);
  const ServoJointMap flipped{-1, 0.2, 7620.0, 1000.0};
  EXPECT_DOUBLE_EQ(counts_exact(flipped, 0.7), 7120.0);
  EXPECT_DOUBLE_EQ(angle_from_counts(flipped, 7120.0), 0.7);
}

TEST(ServoMap, RoundingSaturatesInsteadOfOverflowing) {
  const ServoJointMap m{};
  EXPECT_EQ(counts_rounded(m, 1e300), std::numeric_limits<int>::max());
  EXPECT_EQ(counts_rounded(m, -1e300), std::numeric_limits<int>::min());
  EXPECT_EQ(counts_rounded(m, std::numeric_limits<double>::quiet_NaN()),
            std::numeric_limits<int>::min());
}

}  // namespace
}  // namespace mealassist::arm
