// The feeding loop's per-frame path (both detections, the observer with its patch matches and
// the spoon mask, the controller, the motion executor) allocates nothing once warm. This
// executable replaces the global operator new / delete with counting versions.
#include <gtest/gtest.h>

#include <vector>

#include "common/counting_new.hpp"
#include "mealassist/app/run_config.hpp"
#include "mealassist/control/controller.hpp"
#include "mealassist/control/motion.hpp"
#include "mealassist/control/observer.hpp"
#include "mealassist/io/image_file.hpp"
#include "mealassist/io/stereo_source.hpp"
#include "mealassist/stereo/model.hpp"
#include "mealassist/vision/detector.hpp"

namespace ma = mealassist;

TEST(FeedingLoop, APairToAServoCommandAllocatesNothingOnceWarm) {
  // Pairs over a whole bite (closed, opening, open, spoon approaching) rendered up front.
  const ma::app::RunConfig c = ma::app::default_run_config();
  const ma::arm::Arm arm(c.arm);
  ma::io::SceneSource src(ma::io::builtin_scene_script("meal"), {}, 30.0);
  std::vector<ma::io::StereoFrame> pairs;
  ma::io::StereoFrame f;
  for (int k = 0; k < 330 && src.next(f); ++k)
    if (k % 5 == 0) {
      pairs.push_back(f);
      pairs.back().left = f.left.clone();  // the source renders into the same buffers
      pairs.back().right = f.right.clone();
    }
  const auto model =
      ma::stereo::make_model(ma::stereo::ModelKind::kPinhole, ma::stereo::thesis_hardware());
  ma::vision::Detector left(ma::vision::DetectorConfig::defaults()),
      right(ma::vision::DetectorConfig::defaults());
  ma::control::Observer observer(c.perception);
  ma::control::ControllerConfig cc = c.controller;
  cc.stale_frame_s = 0.5;  // every fifth pair of the scene is kept
  ma::control::Controller controller(cc, arm);
  ma::control::MotionExecutor exec(arm, c.motion, arm.solve_planar(c.motion.home_tip_mm).angles);
  ma::control::Input start;
  start.command = ma::control::Command::start;
  controller.step(start);
  long allocs = 0;
  int goals = 0, sent = 0, tracked = 0;
  ma::vision::FaceTrack tl, tr;  // each camera tracked, as `mealassist run` does
  ma::vision::DetectionResult dl, dr;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const double t = static_cast<double>(i) * 5.0 / 30.0;
    const long before = ma_test_alloc_count();
    const auto lv = ma::io::view_of(pairs[i].left), rv = ma::io::view_of(pairs[i].right);
    left.detect(lv, tl, dl);
    tl = ma::vision::next_track(dl, tl);
    right.detect(rv, tr, dr);
    tr = ma::vision::next_track(dr, tr);
    tracked += (dl.tracked ? 1 : 0) + (dr.tracked ? 1 : 0);
    auto fl = ma::control::features_of(dl);
    auto fr = ma::control::features_of(dr);
    fl.image = &lv;
    fr.image = &rv;
    fl.mask[0] = fr.mask[0] = {{300, 400}, {500, 380}, 12.0};  // an arm link in both views
    fl.mask_count = fr.mask_count = 1;
    const auto po = observer.update(t, fl, fr, *model);
    ma::control::Input in;
    in.t_s = t;
    in.has_frame = true;
    in.frame = po.obs;
    in.motion = exec.status();
    const auto out = controller.step(in);
    if (out.new_goal) {
      exec.start(out.goal, t);
      ++goals;
    }
    if (exec.tick(t).send) ++sent;
    if (i >= 3) allocs += ma_test_alloc_count() - before;  // after the first pairs (warm-up)
  }
  EXPECT_EQ(allocs, 0);
  EXPECT_GT(goals, 0);  // the path did real work: a bite was started
  EXPECT_GT(sent, 0);
  EXPECT_GT(tracked, 0);  // the tracked path ran too
}
