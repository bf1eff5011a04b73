// The validated arm: frames, target checks with reasons, config validation.
#include "mealassist/arm/arm.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "mealassist/common/error.hpp"

namespace mealassist::arm {
namespace {

using ::testing::HasSubstr;

const double kNan = std::numeric_limits<double>::quiet_NaN();

TEST(CameraToArm, ThesisTransformIsEquation41) {
  const CameraToArm t = CameraToArm::thesis();
  const ArmPointMm a = t.apply(CameraPointMm{12.0, -4.0, 530.0});
  EXPECT_DOUBLE_EQ(a.x_mm, -12.0);          // x3 = -X
  EXPECT_DOUBLE_EQ(a.y_mm, 530.0 - 350.0);  // y3 = Z - 350
  EXPECT_DOUBLE_EQ(a.z_mm, -4.0);           // height off the plane = camera Y
  EXPECT_NO_THROW(validate(t));
  const ArmPointMm b = CameraToArm::thesis(400.0).apply(CameraPointMm{0.0, 0.0, 530.0});
  EXPECT_DOUBLE_EQ(b.y_mm, 130.0);
}

TEST(CameraToArm, InverseUndoesApplyForAnyRotation) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n = 0; n < 200; ++n) {
    // Random rotation from a random unit quaternion.
    double w = u(rng), x = u(rng), y = u(rng), z = u(rng);
    const double norm = std::sqrt(w * w + x * x + y * y + z * z);
    w /= norm;
    x /= norm;
    y /= norm;
    z /= norm;
    CameraToArm t;
    t.rotation = {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),
                  2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                  2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y)};
    t.translation_mm = {100 * u(rng), 100 * u(rng), 100 * u(rng)};
    ASSERT_NO_THROW(validate(t));
    const CameraPointMm p{300 * u(rng), 300 * u(rng), 300 * u(rng)};
    const CameraPointMm back = t.inverse(t.apply(p));
    ASSERT_NEAR(back.x_mm, p.x_mm, 1e-9);
    ASSERT_NEAR(back.y_mm, p.y_mm, 1e-9);
    ASSERT_NEAR(back.z_mm, p.z_mm, 1e-9);
  }
}

TEST(CameraToArm, RejectsMirrorsSkewAndNan) {
  CameraToArm mirror;
  mirror.rotation = {1, 0, 0, 0, 0, 1, 0, 1, 0};  // det -1
  EXPECT_THROW(validate(mirror), ConfigError);
  CameraToArm skew;
  skew.rotation = {1, 0.1, 0, 0, 1, 0, 0, 0, 1};
  EXPECT_THROW(validate(skew), ConfigError);
  CameraToArm scaled;
  scaled.rotation = {2, 0, 0, 0, 2, 0, 0, 0, 2};
  EXPECT_THROW(validate(scaled), ConfigError);
  CameraToArm nan_t;
  nan_t.translation_mm[1] = kNan;
  EXPECT_THROW(validate(nan_t), ConfigError);
}

TEST(Arm, MouthInFrontOfTheArmGivesSafeCountsAndTheRightTip) {
  const Arm arm;
  // Mouth 550 mm from the cameras, 8 mm toward the left camera, 3 mm above the plane.
  const JointTarget t = arm.solve(CameraPointMm{8.0, 3.0, 550.0});
  ASSERT_TRUE(t.ok()) << to_string(t.reason);
  EXPECT_DOUBLE_EQ(t.out_of_plane_mm, 3.0);
  const ArmPose p = arm.forward(t.angles);
  EXPECT_NEAR(p.tip.x_mm, -8.0, 1e-6);
  EXPECT_NEAR(p.tip.y_mm, 200.0, 1e-6);
  for (int i = 0; i < kJointCount; ++i) {
    EXPECT_GE(t.counts[i], 4000);
    EXPECT_LE(t.counts[i], 11000);
    EXPECT_EQ(t.counts[i],
              counts_rounded(arm.config().servos[static_cast<std::size_t>(i)], t.angles[i]));
  }
}

// Worked example at (0, 200): wrist (0, 115), theta2 = acos(4108 / 9108) = 63.19 deg,
// theta1 = 90 - 30.79 deg, theta3 = 90 - theta1 - theta2; counts by (4.13).
TEST(Arm, WorkedExampleStraightAhead) {
  const Arm arm;
  const JointTarget t = arm.solve_planar({0.0, 200.0});
  ASSERT_TRUE(t.ok());
  const double th2 = std::acos(4108.0 / 9108.0);
  const double th1 = kPi / 2 - std::atan2(66.0 * std::sin(th2), 69.0 + 66.0 * std::cos(th2));
  EXPECT_NEAR(t.angles[1], th2, 1e-12);
  EXPECT_NEAR(t.angles[0], th1, 1e-12);
  EXPECT_NEAR(t.angles[2], kPi / 2 - th1 - th2, 1e-12);
  const double k = kKappaCountsPerRad;
  EXPECT_EQ(t.counts[0], std::lround(7500 + k * (kPi / 2 - th1)));
  EXPECT_EQ(t.counts[1], std::lround(7500 - k * th2));
  EXPECT_EQ(t.counts[2], std::lround(7500 + k * (kPi / 2 - th1 - th2)));
}

TEST(Arm, RefusesEachKindOfBadTargetWithItsReason) {
  const Arm arm;
  EXPECT_EQ(arm.solve(CameraPointMm{kNan, 0.0, 550.0}).reason, Refusal::non_finite);
  EXPECT_EQ(arm.solve(ArmPointMm{0.0, std::numeric_limits<double>::infinity(), 0.0}).reason,
            Refusal::non_finite);

  const JointTarget high = arm.solve(CameraPointMm{0.0, -25.0, 550.0});
  EXPECT_EQ(high.reason, Refusal::out_of_plane);
  EXPECT_DOUBLE_EQ(high.out_of_plane_mm, -25.0);
  EXPECT_EQ(arm.solve(CameraPointMm{0.0, 10.5, 550.0}).reason, Refusal::out_of_plane);
  EXPECT_TRUE(arm.solve(CameraPointMm{0.0, 10.0, 550.0}).ok());  // tolerance is inclusive

  EXPECT_EQ(arm.solve(CameraPointMm{0.0, 0.0, 800.0}).reason, Refusal::too_far);
  EXPECT_EQ(arm.solve(CameraPointMm{0.0, 0.0, 350.0 + 85.0}).reason, Refusal::too_near);

  // Tip low and to the right: link 1 would have to point below the arm's x axis.
  const JointTarget low = arm.solve_planar({100.0, 40.0});
  EXPECT_EQ(low.reason, Refusal::joint_limit);
  EXPECT_EQ(low.joint, 1);
  EXPECT_LT(low.angles[0], 0.0);

  // Folded elbow (|theta2| ~ 170 deg) is beyond joint 2's +-135 deg.
  const JointTarget folded = arm.solve_planar({0.0, 85.0 + 12.0});
  EXPECT_EQ(folded.reason, Refusal::joint_limit);
  EXPECT_EQ(folded.joint, 2);
}

TEST(Arm, RefusesCountsOutsideTheSafeRangeAndNamesTheJoint) {
  ArmConfig cfg;
  cfg.safe_counts = {6500, 8500};
  const Arm arm(cfg);
  const JointTarget t = arm.solve_planar({0.0, 200.0});  // s2 = 7500 - k * 1.10 = 5627
  EXPECT_EQ(t.reason, Refusal::outside_safe_counts);
  EXPECT_EQ(t.joint, 2);
  EXPECT_TRUE(arm.solve_planar({0.0, 219.0}).ok());
}

TEST(Arm, CheckRefusesAnglesOutsideLimitsOrNotFinite) {
  const Arm arm;
  EXPECT_TRUE(arm.check(JointAngles{{1.0, 0.5, -0.2}}).ok());
  JointTarget t = arm.check(JointAngles{{1.0, 0.5, 2.5}});
  EXPECT_EQ(t.reason, Refusal::joint_limit);
  EXPECT_EQ(t.joint, 3);
  t = arm.check(JointAngles{{1.0, kNan, 0.0}});
  EXPECT_EQ(t.reason, Refusal::non_finite);
  EXPECT_EQ(t.joint, 2);
  t = arm.check(JointAngles{{-0.01, 0.0, 0.0}});
  EXPECT_EQ(t.reason, Refusal::joint_limit);
  EXPECT_EQ(t.joint, 1);
}

// No silent clamp: over a dense grid, an accepted target's FK is the target and its counts are
// exactly the rounded conversion of its angles, inside the safe range; a refused one has a reason.
TEST(Arm, AcceptedTargetsAreExactAndRefusedOnesSayWhy) {
  const Arm arm;
  int accepted = 0, refused = 0;
  for (double x = -140.0; x <= 140.0; x += 2.0) {
    for (double y = -60.0; y <= 225.0; y += 2.0) {
      const JointTarget t = arm.solve_planar({x, y});
      if (!t.ok()) {
        ASSERT_NE(t.reason, Refusal::none);
        ++refused;
        continue;
      }
      ++accepted;
      const ArmPose p = arm.forward(t.angles);
      ASSERT_NEAR(p.tip.x_mm, x, 1e-6);
      ASSERT_NEAR(p.tip.y_mm, y, 1e-6);
      for (int i = 0; i < kJointCount; ++i) {
        const auto j = static_cast<std::size_t>(i);
        ASSERT_GE(t.angles[i], arm.config().joint_limits[j].min_rad);
        ASSERT_LE(t.angles[i], arm.config().joint_limits[j].max_rad);
        ASSERT_EQ(t.counts[i], counts_rounded(arm.config().servos[j], t.angles[i]));
        ASSERT_GE(t.counts[i], arm.config().safe_counts.min_counts);
        ASSERT_LE(t.counts[i], arm.config().safe_counts.max_counts);
      }
    }
  }
  EXPECT_GT(accepted, 3000);
  EXPECT_GT(refused, 3000);
}

TEST(Arm, NegativeElbowBranchIsSelectable) {
  ArmConfig cfg;
  cfg.elbow = Elbow::negative_theta2;
  const Arm arm(cfg);
  const JointTarget t = arm.solve_planar({-20.0, 190.0});
  ASSERT_TRUE(t.ok()) << to_string(t.reason);
  EXPECT_LT(t.angles[1], 0.0);
  const ArmPose p = arm.forward(t.angles);
  EXPECT_NEAR(p.tip.x_mm, -20.0, 1e-6);
  EXPECT_NEAR(p.tip.y_mm, 190.0, 1e-6);
}

// A camera at the person's side (thesis Fig. 4.10): the transform is config, the arm is the same.
TEST(Arm, AnyRigidCameraMountingReachesTheSameArmTarget) {
  ArmConfig cfg;
  // Camera looking along the arm's -x axis from 400 mm to its right: arm x = 400 - Z,
  // arm y = X + 150, arm z = -Y.
  cfg.camera_to_arm.rotation = {0, 0, -1, 1, 0, 0, 0, -1, 0};
  cfg.camera_to_arm.translation_mm = {400.0, 150.0, 0.0};
  const Arm arm(cfg);
  const ArmPointMm want{15.0, 180.0, 2.0};
  const CameraPointMm seen = cfg.camera_to_arm.inverse(want);
  const JointTarget t = arm.solve(seen);
  ASSERT_TRUE(t.ok()) << to_string(t.reason);
  const ArmPose p = arm.forward(t.angles);
  EXPECT_NEAR(p.tip.x_mm, 15.0, 1e-6);
  EXPECT_NEAR(p.tip.y_mm, 180.0, 1e-6);
  EXPECT_NEAR(t.out_of_plane_mm, 2.0, 1e-9);
}

TEST(Arm, JointWindowPicksTheEquivalentAngleInsideTheLimits) {
  ArmConfig cfg;
  cfg.joint_limits[2] = {0.0, 2.0 * kPi};  // joint 3 described over 0..2 pi
  cfg.safe_counts = {3500, 11500};
  cfg.servos[2].theta_at_centre_rad = kPi;  // and its servo centred at pi
  const Arm arm(cfg);
  const JointTarget t = arm.solve_planar({0.0, 170.0});  // theta3 = -0.92 rad -> 2 pi - 0.92
  ASSERT_TRUE(t.ok()) << to_string(t.reason);
  EXPECT_GT(t.angles[2], kPi);
  const ArmPose p = arm.forward(t.angles);
  EXPECT_NEAR(p.tip.y_mm, 170.0, 1e-6);
}

struct BadConfig {
  std::string name;
  std::function<void(ArmConfig&)> breaks;
  std::string message_part;
};

TEST(ArmConfig, DefaultsAreValid) { EXPECT_NO_THROW(validate(ArmConfig{})); }

TEST(ArmConfig, EveryBrokenFieldIsRejectedWithItsName) {
  const std::vector<BadConfig> cases = {
      {"zero link", [](ArmConfig& c) { c.links.l2_mm = 0.0; }, "l2_mm"},
      {"negative link", [](ArmConfig& c) { c.links.l1_mm = -69.0; }, "l1_mm"},
      {"nan link", [](ArmConfig& c) { c.links.l3_mm = kNan; }, "l3_mm"},
      {"mirror transform", [](ArmConfig& c) { c.camera_to_arm.rotation[0] = 1.0; }, "rotation"},
      {"negative tolerance", [](ArmConfig& c) { c.plane_tolerance_mm = -1.0; },
       "plane_tolerance_mm"},
      {"bad elbow", [](ArmConfig& c) { c.elbow = static_cast<Elbow>(7); }, "elbow"},
      {"min above max",
       [](ArmConfig& c) {
         c.joint_limits[1] = {1.0, -1.0};
       },
       "joint 2"},
      {"nan limit", [](ArmConfig& c) { c.joint_limits[0].max_rad = kNan; }, "joint 1"},
      {"limit wider than a turn",
       [](ArmConfig& c) {
         c.joint_limits[2] = {-4.0, 4.0};
       },
       "joint 3"},
      {"zero sign", [](ArmConfig& c) { c.servos[0].sign = 0; }, "sign"},
      {"sign two", [](ArmConfig& c) { c.servos[1].sign = 2; }, "sign"},
      {"zero kappa", [](ArmConfig& c) { c.servos[2].counts_per_rad = 0.0; }, "counts_per_rad"},
      {"centre off range", [](ArmConfig& c) { c.servos[0].centre_counts = 12000.0; },
       "centre_counts"},
      {"safe min below ICS",
       [](ArmConfig& c) {
         c.safe_counts = {3000, 11000};
       },
       "safe count"},
      {"safe max above ICS",
       [](ArmConfig& c) {
         c.safe_counts = {4000, 12000};
       },
       "safe count"},
      {"safe range empty",
       [](ArmConfig& c) {
         c.safe_counts = {8000, 7000};
       },
       "safe count"},
  };
  for (const BadConfig& bc : cases) {
    ArmConfig cfg;
    bc.breaks(cfg);
    try {
      Arm arm(cfg);
      ADD_FAILURE() << bc.name << ": accepted";
    } catch (const ConfigError& e) {
      EXPECT_THAT(std::string(e.what()), HasSubstr(bc.message_part)) << bc.name;
    }
  }
}

}  // namespace
}  // namespace mealassist::arm
