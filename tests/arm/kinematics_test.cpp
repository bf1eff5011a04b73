// FK / IK of the thesis's 3-link arm (thesis 4.2-4.11).
#include "mealassist/arm/kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace mealassist::arm {
namespace {

constexpr double kTolMm = 1e-6;
const LinkLengthsMm kLinks{};  // 69, 66, 85

double wrap_pi(double a) { return std::remainder(a, 2.0 * kPi); }

TEST(ForwardKinematics, PowerOnAnglesPutEveryLinkAlongY) {
  const ArmPose p = forward_kinematics(kLinks, JointAngles{{kPi / 2, 0.0, 0.0}});
  EXPECT_NEAR(p.elbow.x_mm, 0.0, 1e-12);
  EXPECT_NEAR(p.elbow.y_mm, 69.0, 1e-12);
  EXPECT_NEAR(p.wrist.x_mm, 0.0, 1e-12);
  EXPECT_NEAR(p.wrist.y_mm, 135.0, 1e-12);
  EXPECT_NEAR(p.tip.x_mm, 0.0, 1e-12);
  EXPECT_NEAR(p.tip.y_mm, 220.0, 1e-12);
  EXPECT_NEAR(p.tool_angle_rad, kPi / 2, 1e-15);
}

TEST(ForwardKinematics, MatchesThesisEquations42To44) {
  const JointAngles q{{0.3, 0.9, -0.4}};
  const ArmPose p = forward_kinematics(kLinks, q);
  const double x1 = 69 * std::cos(0.3), y1 = 69 * std::sin(0.3);
  const double x2 = x1 + 66 * std::cos(1.2), y2 = y1 + 66 * std::sin(1.2);
  EXPECT_NEAR(p.wrist.x_mm, x2, 1e-12);
  EXPECT_NEAR(p.wrist.y_mm, y2, 1e-12);
  EXPECT_NEAR(p.tip.x_mm, x2 + 85 * std::cos(0.8), 1e-12);
  EXPECT_NEAR(p.tip.y_mm, y2 + 85 * std::sin(0.8), 1e-12);
}

// Dense 0.5 mm grid over the whole box around the workspace, both elbow branches: every point
// whose wrist lies in the annulus |l1-l2| <= r <= l1+l2 is solved and FK brings it back to
// 1e-6 mm with the spoon parallel to +y; every other point is refused with the right reason.
TEST(InverseKinematics, FkOfIkIsIdentityOverDenseWorkspaceGrid) {
  int solved = 0;
  for (Elbow elbow : {Elbow::positive_theta2, Elbow::negative_theta2}) {
    for (double x = -137.0; x <= 137.0; x += 0.5) {
      for (double y = -52.0; y <= 222.0; y += 0.5) {
        const double r = std::hypot(x, y - 85.0);
        const IkResult ik = inverse_kinematics(kLinks, {x, y}, elbow);
        if (r > 135.0) {
          ASSERT_EQ(ik.status, Refusal::too_far) << x << "," << y;
          continue;
        }
        if (r < 3.0) {
          ASSERT_EQ(ik.status, Refusal::too_near) << x << "," << y;
          continue;
        }
        ASSERT_EQ(ik.status, Refusal::none) << x << "," << y;
        const ArmPose p = forward_kinematics(kLinks, ik.angles);
        ASSERT_NEAR(p.tip.x_mm, x, kTolMm) << x << "," << y;
        ASSERT_NEAR(p.tip.y_mm, y, kTolMm) << x << "," << y;
        ASSERT_NEAR(wrap_pi(p.tool_angle_rad - kPi / 2), 0.0, 1e-12);
        if (elbow == Elbow::positive_theta2) {
          ASSERT_GE(ik.angles[1], 0.0);
        } else {
          ASSERT_LE(ik.angles[1], 0.0);
        }
        ++solved;
      }
    }
  }
  // Annulus area pi (135^2 - 3^2) = 57 000 mm^2 -> ~229 000 points per branch at 0.5 mm.
  EXPECT_GT(solved, 2 * 225000);
}

TEST(InverseKinematics, ReachBoundariesAreSolvedExactly) {
  // Straight up: the power-on pose, wrist exactly at l1 + l2.
  IkResult ik = inverse_kinematics(kLinks, {0.0, 220.0}, Elbow::positive_theta2);
  ASSERT_EQ(ik.status, Refusal::none);
  EXPECT_NEAR(ik.angles[0], kPi / 2, 1e-12);
  EXPECT_NEAR(ik.angles[1], 0.0, 1e-12);
  EXPECT_NEAR(ik.angles[2], 0.0, 1e-12);
  // Folded: wrist exactly at l1 - l2 = 3 mm.
  ik = inverse_kinematics(kLinks, {3.0, 85.0}, Elbow::positive_theta2);
  ASSERT_EQ(ik.status, Refusal::none);
  const ArmPose p = forward_kinematics(kLinks, ik.angles);
  EXPECT_NEAR(p.tip.x_mm, 3.0, kTolMm);
  EXPECT_NEAR(p.tip.y_mm, 85.0, kTolMm);
  EXPECT_NEAR(std::fabs(ik.angles[1]), kPi, 1e-9);
}

TEST(InverseKinematics, RefusesUnreachableAndNonFiniteTargetsWithTheReason) {
  const Elbow e = Elbow::positive_theta2;
  EXPECT_EQ(inverse_kinematics(kLinks, {0.0, 220.001}, e).status, Refusal::too_far);
  EXPECT_EQ(inverse_kinematics(kLinks, {300.0, 0.0}, e).status, Refusal::too_far);
  EXPECT_EQ(inverse_kinematics(kLinks, {0.0, 85.0}, e).status, Refusal::too_near);
  EXPECT_EQ(inverse_kinematics(kLinks, {2.0, 86.0}, e).status, Refusal::too_near);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(inverse_kinematics(kLinks, {nan, 100.0}, e).status, Refusal::non_finite);
  EXPECT_EQ(inverse_kinematics(kLinks, {0.0, inf}, e).status, Refusal::non_finite);
  EXPECT_EQ(inverse_kinematics(kLinks, {-inf, inf}, e).status, Refusal::non_finite);
}

// Seeded property: any pose with the spoon along +y is recovered by IK on its own branch.
TEST(InverseKinematics, RecoversRandomPosesOnTheirBranch) {
  std::mt19937_64 rng(20261213);
  std::uniform_real_distribution<double> t1(-0.5 * kPi, 1.5 * kPi);
  std::uniform_real_distribution<double> t2(-3.0, 3.0);
  for (int n = 0; n < 20000; ++n) {
    const double a = t1(rng), b = t2(rng);
    const JointAngles q{{a, b, kPi / 2 - a - b}};
    const ArmPose p = forward_kinematics(kLinks, q);
    const IkResult ik =
        inverse_kinematics(kLinks, p.tip, b >= 0 ? Elbow::positive_theta2 : Elbow::negative_theta2);
    ASSERT_EQ(ik.status, Refusal::none);
    ASSERT_NEAR(ik.angles[0], a, 1e-9) << n;
    ASSERT_NEAR(ik.angles[1], b, 1e-9) << n;
    ASSERT_NEAR(wrap_pi(ik.angles[2] - (kPi / 2 - a - b)), 0.0, 1e-9) << n;
    ASSERT_GT(ik.angles[2], -kPi);
    ASSERT_LE(ik.angles[2], kPi);
  }
}

// The thesis's own closed form (4.7)-(4.10), for the wrist right of the base (x2 >= 0), where
// it is correct: our atan2 form gives the same angles.
TEST(InverseKinematics, AgreesWithThesisFormWhereTheWristIsRightOfTheBase) {
  for (double x = 0.0; x <= 130.0; x += 5.0) {
    for (double y = 90.0; y <= 215.0; y += 5.0) {
      const double x2 = x, y2 = y - 85.0;
      const double r = std::hypot(x2, y2);
      if (r > 135.0 || r < 3.0) continue;
      const double th2 =
          std::acos((x2 * x2 + y2 * y2 - 69.0 * 69.0 - 66.0 * 66.0) / (2.0 * 69.0 * 66.0));
      const double phi = std::atan(66.0 * std::sin(th2) / (69.0 + 66.0 * std::cos(th2)));
      const double th1 = std::asin(y2 / r) - phi;
      const double th3 = kPi / 2 - th1 - th2;
      const IkResult ik = inverse_kinematics(kLinks, {x, y}, Elbow::positive_theta2);
      ASSERT_EQ(ik.status, Refusal::none);
      EXPECT_NEAR(ik.angles[0], th1, 1e-9) << x << "," << y;
      EXPECT_NEAR(ik.angles[1], th2, 1e-9) << x << "," << y;
      EXPECT_NEAR(ik.angles[2], th3, 1e-9) << x << "," << y;
    }
  }
}

// Why we do not copy (4.8)-(4.10) literally: left of the base the asin form misses the point.
TEST(InverseKinematics, ThesisAsinFormLosesTheQuadrantLeftOfTheBase) {
  const double x = -60.0, y = 150.0;
  const double x2 = x, y2 = y - 85.0, r = std::hypot(x2, y2);
  const double th2 = std::acos((r * r - 69.0 * 69.0 - 66.0 * 66.0) / (2.0 * 69.0 * 66.0));
  const double gamma = -th2;  // (4.10), x2 < 0
  const double th1 =
      std::asin(y2 / r) - std::atan(66.0 * std::sin(gamma) / (69.0 + 66.0 * std::cos(gamma)));
  const ArmPose thesis = forward_kinematics(kLinks, JointAngles{{th1, th2, kPi / 2 - th1 - th2}});
  EXPECT_GT(std::hypot(thesis.tip.x_mm - x, thesis.tip.y_mm - y), 10.0);
  const IkResult ik = inverse_kinematics(kLinks, {x, y}, Elbow::positive_theta2);
  ASSERT_EQ(ik.status, Refusal::none);
  const ArmPose ours = forward_kinematics(kLinks, ik.angles);
  EXPECT_NEAR(ours.tip.x_mm, x, kTolMm);
  EXPECT_NEAR(ours.tip.y_mm, y, kTolMm);
}

TEST(Refusal, EveryReasonHasAStableName) {
  EXPECT_STREQ(to_string(Refusal::none), "none");
  EXPECT_STREQ(to_string(Refusal::non_finite), "non_finite");
  EXPECT_STREQ(to_string(Refusal::out_of_plane), "out_of_plane");
  EXPECT_STREQ(to_string(Refusal::too_far), "too_far");
  EXPECT_STREQ(to_string(Refusal::too_near), "too_near");
  EXPECT_STREQ(to_string(Refusal::joint_limit), "joint_limit");
  EXPECT_STREQ(to_string(Refusal::outside_safe_counts), "outside_safe_counts");
  EXPECT_STREQ(to_string(Refusal::singular), "singular");
  EXPECT_STREQ(to_string(Refusal::state_over_limit), "state_over_limit");
}

}  // namespace
}  // namespace mealassist::arm
