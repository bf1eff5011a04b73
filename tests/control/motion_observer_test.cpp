// The motion executor (goals -> checked servo counts) and the stereo observer (two views ->
// one filtered 3D mouth with a verdict).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "mealassist/common/error.hpp"
#include "mealassist/control/motion.hpp"
#include "mealassist/control/observer.hpp"
#include "mealassist/stereo/calibration.hpp"
#include "mealassist/stereo/model.hpp"

namespace ma = mealassist;
using ma::control::MotionExecutor;
using ma::control::MotionGoal;
using ma::control::MotionKind;

namespace {

ma::arm::Arm test_arm() {
  ma::arm::ArmConfig c;
  c.camera_to_arm = ma::arm::CameraToArm::thesis(305.0);
  c.camera_to_arm.translation_mm[2] = 80.0;
  return ma::arm::Arm(c);
}

MotionExecutor at_home(const ma::arm::Arm& arm) {
  ma::control::MotionConfig mc;
  return MotionExecutor(arm, mc, arm.solve_planar(mc.home_tip_mm).angles);
}

// Runs the executor's ticks until it arrives (or t_max); returns the last tick.
ma::control::MotionTick run_until_arrived(MotionExecutor& ex, double t0, double t_max,
                                          int* sent = nullptr) {
  ma::control::MotionTick last;
  for (double t = t0; t <= t_max; t += 0.02) {
    const auto k = ex.tick(t);
    if (k.send) {
      last = k;
      if (sent) ++*sent;
    }
    if (ex.status().arrived) break;
  }
  return last;
}

}  // namespace

TEST(MotionExecutor, JointMoveReachesTheStandOffAndEverySampleIsSafe) {
  const auto arm = test_arm();
  auto ex = at_home(arm);
  const MotionGoal g{MotionKind::standoff, 1, {0.0, 165.0}, 150.0};
  const auto s = ex.start(g, 0.0);
  ASSERT_FALSE(s.refused) << ma::arm::to_string(s.refusal);
  int sent = 0;
  for (double t = 0.0; t < 5.0 && !ex.status().arrived; t += 0.02) {
    const auto k = ex.tick(t);
    if (!k.send) continue;
    ++sent;
    for (int j = 0; j < 3; ++j) {
      EXPECT_GE(k.counts[j], arm.config().safe_counts.min_counts);
      EXPECT_LE(k.counts[j], arm.config().safe_counts.max_counts);
    }
  }
  EXPECT_TRUE(ex.status().arrived);
  EXPECT_GT(sent, 10);
  const auto tip = ex.commanded_tip();
  EXPECT_NEAR(tip.x_mm, 0.0, 1e-6);
  EXPECT_NEAR(tip.y_mm, 165.0, 1e-6);
}

TEST(MotionExecutor, LineEntryKeepsTheSpoonOnItsAxisAtTheEntrySpeed) {
  const auto arm = test_arm();
  auto ex = at_home(arm);
  ASSERT_FALSE(ex.start({MotionKind::standoff, 1, {0.0, 165.0}, 150.0}, 0.0).refused);
  run_until_arrived(ex, 0.0, 5.0);
  ASSERT_TRUE(ex.status().arrived);
  ASSERT_FALSE(ex.start({MotionKind::enter, 2, {0.0, 208.0}, 40.0}, 5.0).refused);
  double prev_y = 165.0, t_end = 0.0;
  for (double t = 5.0; t < 10.0 && !ex.status().arrived; t += 0.02) {
    ex.tick(t);
    const auto tip = ex.commanded_tip();
    EXPECT_NEAR(tip.x_mm, 0.0, 0.05);
    EXPECT_GE(tip.y_mm, prev_y - 1e-9);
    EXPECT_LE((tip.y_mm - prev_y) / 0.02, 40.0 * 1.05 + 1e-6);  // never faster than asked
    prev_y = tip.y_mm;
    t_end = t;
  }
  EXPECT_NEAR(prev_y, 208.0, 1e-6);
  EXPECT_GE(t_end - 5.0, 43.0 / 40.0);  // 43 mm at <= 40 mm/s
}

TEST(MotionExecutor, UnreachableGoalIsRefusedAndNothingIsSent) {
  const auto arm = test_arm();
  auto ex = at_home(arm);
  const auto s = ex.start({MotionKind::standoff, 7, {0.0, 400.0}, 150.0}, 0.0);
  EXPECT_TRUE(s.refused);
  EXPECT_EQ(s.goal_id, 7);
  EXPECT_EQ(s.refusal, ma::arm::Refusal::too_far);
  EXPECT_FALSE(ex.tick(0.02).send);
}

TEST(MotionExecutor, HoldStopsSendingAtOnce) {
  const auto arm = test_arm();
  auto ex = at_home(arm);
  ASSERT_FALSE(ex.start({MotionKind::standoff, 1, {0.0, 165.0}, 150.0}, 0.0).refused);
  ex.tick(0.0);
  ex.tick(0.2);
  ex.start({MotionKind::hold, 2, {}, 0.0}, 0.21);
  for (double t = 0.22; t < 2.0; t += 0.02) EXPECT_FALSE(ex.tick(t).send);
}

TEST(MotionExecutor, RetractMidMoveContinuesSmoothlyHome) {
  const auto arm = test_arm();
  auto ex = at_home(arm);
  ASSERT_FALSE(ex.start({MotionKind::standoff, 1, {0.0, 165.0}, 150.0}, 0.0).refused);
  for (double t = 0.0; t < 0.4; t += 0.02) ex.tick(t);
  ASSERT_FALSE(ex.start({MotionKind::home, 2, {}, 60.0}, 0.4).refused);
  run_until_arrived(ex, 0.4, 10.0);
  ASSERT_TRUE(ex.status().arrived);
  const auto tip = ex.commanded_tip();
  EXPECT_NEAR(tip.x_mm, ma::control::MotionConfig{}.home_tip_mm.x_mm, 1e-6);
  EXPECT_NEAR(tip.y_mm, ma::control::MotionConfig{}.home_tip_mm.y_mm, 1e-6);
}

namespace {

// Drives an executor from rest at `from` toward the stand-off point `to` for `ticks` command ticks,
// then asks for home: the move from that moving state swings a joint past the safe counts, so
// the arm stops first. Checks every later tick (sent, inside the safe counts, within the joint
// speed limit) until home is reached, and returns the commanded poses.
std::vector<ma::arm::JointAngles> retract_stopping_first(const ma::arm::Arm& arm,
                                                         const ma::control::MotionConfig& mc,
                                                         ma::arm::PlanarPointMm from,
                                                         ma::arm::PlanarPointMm to, double speed,
                                                         int ticks, double home_speed) {
  MotionExecutor ex(arm, mc, arm.solve_planar(from).angles);
  EXPECT_FALSE(ex.start({MotionKind::standoff, 1, to, speed}, 0.0).refused);
  for (int k = 0; k <= ticks; ++k) ex.tick(0.02 * k);
  const double t0 = 0.02 * ticks;
  const ma::control::MotionStatus s = ex.start({MotionKind::home, 2, {}, home_speed}, t0);
  EXPECT_FALSE(s.refused) << ma::arm::to_string(s.refusal);
  EXPECT_TRUE(s.stop_first);
  std::vector<ma::arm::JointAngles> poses{ex.commanded()};
  for (int k = 1; k <= 1000 && !ex.status().arrived; ++k) {
    const auto tick = ex.tick(t0 + 0.02 * k);
    EXPECT_FALSE(ex.status().refused) << ma::arm::to_string(ex.status().refusal);
    EXPECT_TRUE(tick.send);
    for (int j = 0; j < ma::arm::kJointCount; ++j) {
      const auto jj = static_cast<std::size_t>(j);
      EXPECT_GE(tick.counts.counts[jj], arm.config().safe_counts.min_counts);
      EXPECT_LE(tick.counts.counts[jj], arm.config().safe_counts.max_counts);
      EXPECT_LE(std::fabs(tick.angles[j] - poses.back()[j]),
                0.02 * mc.limits.max_velocity_rad_s[jj] * (1 + 1e-9));
    }
    poses.push_back(tick.angles);
  }
  EXPECT_TRUE(ex.status().arrived);
  for (int j = 0; j < ma::arm::kJointCount; ++j) EXPECT_DOUBLE_EQ(poses.back()[j], ex.home()[j]);
  return poses;
}

}  // namespace

TEST(MotionExecutor, ARetractionThatWouldSwingPastTheSafeCountsStopsFirstThenGoesHome) {
  // Between two stand-off points, 0.56 s into the move, the joints head fast toward home's
  // side, where joint 3 lies only 112 counts above its lowest safe count: the move home from
  // that state would carry a joint past the safe counts (it was refused, and the arm held).
  const ma::arm::Arm arm;
  const ma::control::MotionConfig mc;
  const auto poses =
      retract_stopping_first(arm, mc, {112.0, 146.0}, {21.0, 155.0}, 150.0, 28, 150.0);
  // The stop is short: within 0.4 s every joint has come to rest once.
  bool rested = false;
  for (std::size_t k = 1; k < 20 && k < poses.size(); ++k) {
    double step = 0.0;
    for (int j = 0; j < ma::arm::kJointCount; ++j)
      step = std::max(step, std::fabs(poses[k][j] - poses[k - 1][j]));
    rested = rested || step < 1e-4;
  }
  EXPECT_TRUE(rested);
}

TEST(MotionExecutor, AStopThatPassesTheMovesGoalOrCannotBePlannedFinishesThatMoveInstead) {
  // The fastest settings (full servo speed, 0.2 s moves, 400 mm/s) near the end of a move:
  // the move runs to its end (checked, at rest) and home follows from there, at 150 mm/s.
  const ma::arm::Arm arm;
  ma::control::MotionConfig mc;
  mc.limits.min_duration_s = 0.2;
  for (double& v : mc.limits.max_velocity_rad_s) v *= 2.0;
  auto passes_through = [&](ma::arm::PlanarPointMm from, ma::arm::PlanarPointMm standoff,
                            int ticks) {
    const auto poses = retract_stopping_first(arm, mc, from, standoff, 400.0, ticks, 150.0);
    const ma::arm::JointAngles goal = arm.solve_planar(standoff).angles;
    for (const auto& p : poses) {
      if (std::fabs(p[0] - goal[0]) < 1e-9 && std::fabs(p[1] - goal[1]) < 1e-9 &&
          std::fabs(p[2] - goal[2]) < 1e-9)
        return true;
    }
    return false;
  };
  // The shortest stop would carry the joints past the stand-off point the move ends on.
  EXPECT_TRUE(passes_through({-3.0, 218.0}, {20.0, 156.0}, 30));
  // The shortest stop would itself leave the safe counts.
  EXPECT_TRUE(passes_through({31.0, 203.0}, {-10.0, 154.0}, 27));
}

TEST(MotionExecutor, AMoveHomeFromAnyInterruptedMoveIsPlannedAndArrives) {
  // Moves between random reachable stand-off points, interrupted at a random tick by a move
  // home: every one is planned (some only by stopping first) and reaches home, every tick sent
  // and inside the safe counts.
  const ma::arm::Arm arm;
  const ma::control::MotionConfig mc;
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int tried = 0, stopped_first = 0;
  while (tried < 3000) {
    const ma::arm::PlanarPointMm a{-120.0 + 240.0 * u(rng), 60.0 + 200.0 * u(rng)};
    const ma::arm::PlanarPointMm b{-120.0 + 240.0 * u(rng), 60.0 + 200.0 * u(rng)};
    const int ticks = 1 + static_cast<int>(u(rng) * 60.0);
    const ma::arm::JointTarget from = arm.solve_planar(a);
    if (!from.ok() || !arm.solve_planar(b).ok()) continue;
    MotionExecutor ex(arm, mc, from.angles);
    ASSERT_FALSE(ex.start({MotionKind::standoff, 1, b, 150.0}, 0.0).refused);
    bool moving = false;
    for (int k = 0; k <= ticks; ++k) moving = ex.tick(0.02 * k).moving;
    if (!moving) continue;
    ++tried;
    const ma::control::MotionStatus s = ex.start({MotionKind::home, 2, {}, 150.0}, 0.02 * ticks);
    ASSERT_FALSE(s.refused) << ma::arm::to_string(s.refusal) << " from (" << a.x_mm << ", "
                            << a.y_mm << ") to (" << b.x_mm << ", " << b.y_mm << ") tick " << ticks;
    stopped_first += s.stop_first ? 1 : 0;
    for (int k = 1; k <= 1000 && !ex.status().arrived; ++k) {
      const auto tick = ex.tick(0.02 * (ticks + k));
      ASSERT_FALSE(ex.status().refused);
      ASSERT_TRUE(tick.send);
      for (int c : tick.counts.counts) ASSERT_TRUE(arm.config().safe_counts.contains(c));
    }
    ASSERT_TRUE(ex.status().arrived);
  }
  std::printf("%d interrupted moves home, %d stopped first\n", tried, stopped_first);
  EXPECT_GT(stopped_first, 0);
}

TEST(MotionExecutor, UnreachableHomeIsAConfigError) {
  const auto arm = test_arm();
  ma::control::MotionConfig mc;
  mc.home_tip_mm = {0.0, 0.0};
  EXPECT_THROW(MotionExecutor(arm, mc, arm.power_on_pose()), ma::ConfigError);
}

// ---- observer ----
namespace {

struct Views {
  ma::control::ViewFeatures left, right;
};

Views project(const ma::stereo::StereoModel& m, ma::CameraPointMm mouth, ma::CameraPointMm eyes) {
  const auto pm = m.project(mouth), pe = m.project(eyes);
  Views v;
  for (auto* f : {&v.left, &v.right}) f->face = true;
  v.left.mouth = {pm.left.x_px, pm.left.y_px};
  v.right.mouth = {pm.right.x_px, pm.right.y_px};
  v.left.eyes = {pe.left.x_px, pe.left.y_px};
  v.right.eyes = {pe.right.x_px, pe.right.y_px};
  // The nostrils halfway between the eyes and the mouth.
  const auto pn = m.project(
      {(mouth.x_mm + eyes.x_mm) / 2, (mouth.y_mm + eyes.y_mm) / 2, (mouth.z_mm + eyes.z_mm) / 2});
  v.left.nostrils = {pn.left.x_px, pn.left.y_px};
  v.right.nostrils = {pn.right.x_px, pn.right.y_px};
  v.left.opening = v.right.opening = 0.3;
  return v;
}

}  // namespace

TEST(Observer, TriangulatesTheMouthOfConsistentViews) {
  const auto model =
      ma::stereo::make_model(ma::stereo::ModelKind::kPinhole, ma::stereo::thesis_hardware());
  ma::control::Observer obs({});
  const Views v = project(*model, {5, -80, 505}, {5, -10, 490});
  const auto po = obs.update(0.0, v.left, v.right, *model);
  ASSERT_EQ(po.verdict, ma::control::PairVerdict::ok);
  EXPECT_TRUE(po.obs.face);
  EXPECT_TRUE(po.obs.mouth_valid);
  EXPECT_NEAR(po.obs.mouth_cam_mm.x_mm, 5.0, 0.05);
  EXPECT_NEAR(po.obs.mouth_cam_mm.y_mm, -80.0, 0.05);
  EXPECT_NEAR(po.obs.mouth_cam_mm.z_mm, 505.0, 0.1);
  EXPECT_NEAR(po.obs.opening, 0.3, 1e-12);
  EXPECT_FALSE(po.obs.head_down);
}

TEST(Observer, TheLipsGapInMmIsTheDistanceOfTheTriangulatedInnerLips) {
  const auto model =
      ma::stereo::make_model(ma::stereo::ModelKind::kPinhole, ma::stereo::thesis_hardware());
  ma::control::Observer obs({});
  Views v = project(*model, {5, -80, 505}, {5, -10, 490});
  // Without lip points: no gap.
  EXPECT_TRUE(std::isnan(obs.update(0.0, v.left, v.right, *model).lip_gap_mm));
  // The inner lips 12 mm apart, the lower one also 3 mm further back (the jaw turns down and
  // back): a gap of hypot(12, 3) mm.
  const auto up = model->project({5, -74, 503}), lo = model->project({5, -86, 506});
  for (auto* f : {&v.left, &v.right}) f->lips = true;
  v.left.lip_upper = {up.left.x_px, up.left.y_px};
  v.right.lip_upper = {up.right.x_px, up.right.y_px};
  v.left.lip_lower = {lo.left.x_px, lo.left.y_px};
  v.right.lip_lower = {lo.right.x_px, lo.right.y_px};
  const auto po = obs.update(0.033, v.left, v.right, *model);
  EXPECT_NEAR(po.lip_gap_mm, std::hypot(12.0, 3.0), 0.05);
  // One view's lower lip off the epipolar line (another point than the other view's): no gap.
  v.right.lip_lower.y += 40.0;
  EXPECT_TRUE(std::isnan(obs.update(0.066, v.left, v.right, *model).lip_gap_mm));
}

TEST(Observer, RejectsViewsWhoseNostrilsAreOffTheEpipolarLine) {
  const auto model =
      ma::stereo::make_model(ma::stereo::ModelKind::kPinhole, ma::stereo::thesis_hardware());
  ma::control::Observer obs({});
  Views v = project(*model, {0, -80, 505}, {0, -10, 490});
  v.right.nostrils.y += 25.0;  // the right view's face is another face
  const auto po = obs.update(0.0, v.left, v.right, *model);
  EXPECT_EQ(po.verdict, ma::control::PairVerdict::epipolar_mismatch);
  EXPECT_FALSE(po.obs.face);
  EXPECT_FALSE(po.obs.mouth_valid);
}

TEST(Observer, AMouthOffTheEpipolarLineKeepsTheFaceButNotItsPosition) {
  const auto model =
      ma::stereo::make_model(ma::stereo::ModelKind::kPinhole, ma::stereo::thesis_hardware());
  ma::control::Observer obs({});
  Views v = project(*model, {0, -80, 505}, {0, -10, 490});
  v.right.mouth.y += 25.0;  // e.g. the spoon pulled the right view's mouth points down
  const auto po = obs.update(0.0, v.left, v.right, *model);
  EXPECT_EQ(po.verdict, ma::control::PairVerdict::mouth_occluded);
  EXPECT_TRUE(po.obs.face);
  EXPECT_FALSE(po.obs.mouth_valid);  // nothing measured yet
}

TEST(Observer, RejectsImplausibleDepth) {
  const auto model =
      ma::stereo::make_model(ma::stereo::ModelKind::kPinhole, ma::stereo::thesis_hardware());
  ma::control::Observer obs({});
  const Views v = project(*model, {0, -80, 2500}, {0, -10, 2490});
  EXPECT_EQ(obs.update(0.0, v.left, v.right, *model).verdict,
            ma::control::PairVerdict::implausible_depth);
}

TEST(Observer, OneViewWithoutAFaceGivesNoFace) {
  const auto model =
      ma::stereo::make_model(ma::stereo::ModelKind::kPinhole, ma::stereo::thesis_hardware());
  ma::control::Observer obs({});
  Views v = project(*model, {0, -80, 505}, {0, -10, 490});
  v.right.face = false;
  const auto po = obs.update(0.0, v.left, v.right, *model);
  EXPECT_EQ(po.verdict, ma::control::PairVerdict::no_face_right);
  EXPECT_FALSE(po.obs.face);
}

TEST(Observer, HeadTiltedBackFromTheEyesIsHeadDown) {
  const auto model =
      ma::stereo::make_model(ma::stereo::ModelKind::kPinhole, ma::stereo::thesis_hardware());
  ma::control::Observer obs({});
  // Eyes 60 mm above the mouth and the mouth 45 mm further away: pitched ~37 deg.
  const Views v = project(*model, {0, -80, 545}, {0, -20, 500});
  const auto po = obs.update(0.0, v.left, v.right, *model);
  EXPECT_NEAR(po.pitch_deg, 36.87, 0.5);
  EXPECT_TRUE(po.obs.head_down);
  EXPECT_EQ(po.verdict, ma::control::PairVerdict::head_down);
}

TEST(Observer, FilterSmoothsSmallStepsAndRestartsOnJumps) {
  const auto model =
      ma::stereo::make_model(ma::stereo::ModelKind::kPinhole, ma::stereo::thesis_hardware());
  ma::control::ObserverConfig cfg;
  cfg.position_tau_s = 0.1;
  ma::control::Observer obs(cfg);
  Views a = project(*model, {0, -80, 505}, {0, -10, 490});
  obs.update(0.0, a.left, a.right, *model);
  Views b = project(*model, {10, -80, 505}, {10, -10, 490});
  const auto po = obs.update(1.0 / 30.0, b.left, b.right, *model);
  const double expect = 10.0 * (1.0 - std::exp(-(1.0 / 30.0) / 0.1));
  EXPECT_NEAR(po.obs.mouth_cam_mm.x_mm, expect, 0.1);
  Views c = project(*model, {80, -80, 505}, {80, -10, 490});  // 70 mm away: a new position
  EXPECT_NEAR(obs.update(2.0 / 30.0, c.left, c.right, *model).obs.mouth_cam_mm.x_mm, 80.0, 0.1);
}

TEST(ObserverConfig, BadValuesNameTheirKey) {
  ma::control::ObserverConfig c;
  c.max_epipolar_px = 0.0;
  try {
    c.validate();
    FAIL();
  } catch (const ma::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("perception.max_epipolar_px"), std::string::npos)
        << e.what();
  }
}
