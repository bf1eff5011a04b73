// The synthetic stereo scene: script parsing, interpolation, rendering against its own ground
// truth, and the project's detector on the rendered views.
#include "mealassist/io/scene.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "mealassist/common/error.hpp"
#include "mealassist/io/image_file.hpp"
#include "mealassist/stereo/model.hpp"
#include "mealassist/vision/align.hpp"
#include "mealassist/vision/detector.hpp"

namespace {

using namespace mealassist;

std::string parse_error(const std::string& text) {
  try {
    io::parse_scene_script(text, "test.scene");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

const std::string kHead = "name test\nduration 10\n";

TEST(SceneScript, ParseErrorsNameTheFileLineAndWord) {
  EXPECT_NE(parse_error(kHead + "at 0 x 0\nat 1 opne 0.5\n").find("test.scene:4:"),
            std::string::npos);
  EXPECT_NE(parse_error(kHead + "at 0 x 0\nat 1 opne 0.5\n").find("'opne'"), std::string::npos);
  EXPECT_NE(parse_error(kHead + "at 0 x abc\n").find("test.scene:3: bad number 'abc' for 'x'"),
            std::string::npos);
  EXPECT_NE(parse_error(kHead + "at 0 z 100\n").find("test.scene:3: 'z' 100 is out of range"),
            std::string::npos);
  EXPECT_NE(parse_error(kHead + "at 0 open 1.5\n").find("'open'"), std::string::npos);
  EXPECT_NE(parse_error(kHead + "at 0\nat 5\nat 4\n").find("test.scene:5: time 4 goes backwards"),
            std::string::npos);
  EXPECT_NE(parse_error(kHead + "at 0\nwobble 3\n").find("test.scene:4: unknown word 'wobble'"),
            std::string::npos);
  EXPECT_NE(
      parse_error(kHead + "at 0\nevent 2 explode\n").find("test.scene:4: unknown event 'explode'"),
      std::string::npos);
  EXPECT_NE(parse_error(kHead + "at 0\nevent 2 frame_drop 0\n").find("'frame_drop' count 0"),
            std::string::npos);
  EXPECT_NE(parse_error(kHead + "at 0\nevent 2 estop now\n").find("unexpected word 'now'"),
            std::string::npos);
  EXPECT_NE(parse_error(kHead + "at 0 x\n").find("test.scene:3: 'x' needs a value"),
            std::string::npos);
  EXPECT_NE(parse_error(kHead + "at 2\n").find("test.scene:3: the first keyframe must be at 0"),
            std::string::npos);
  EXPECT_NE(parse_error(kHead + "at 0\nat 12\n").find("test.scene:4: keyframe at 12 s lies after"),
            std::string::npos);
  EXPECT_NE(parse_error("name x\nat 0\n").find("no 'duration'"), std::string::npos);
  EXPECT_NE(parse_error("duration 0\n").find("test.scene:1: 'duration' 0 is out of range"),
            std::string::npos);
  // Servo silence accepts -1 (until cleared), others do not.
  EXPECT_NO_THROW(io::parse_scene_script(kHead + "at 0\nevent 2 servo_silence -1\n", "t"));
  EXPECT_NE(
      parse_error(kHead + "at 0\nevent 2 frame_corrupt -1\n").find("'frame_corrupt' count -1"),
      std::string::npos);
}

TEST(SceneScript, ParsesEveryWord) {
  const auto s = io::parse_scene_script(
      "# a comment line\n"
      "name  two words   \n"
      "duration 20   # trailing comment\n"
      "at 0 x 1 y -80 z 500 yaw 2 pitch 3 roll 4 open 0 light 1\n"
      "at 5 open 0.9\n"
      "at 9 leave\n"
      "at 10 enter z +520\n"
      "event 1 camera_stall 0.4\n"
      "event 2 frame_drop 3\n"
      "event 2 frame_corrupt\n"
      "event 3 servo_silence 3\n"
      "event 4 servo_garbage 2\n"
      "event 5 estop\n"
      "event 8 release\n"
      "expect bites 3\n"
      "expect outcome face_lost   retract\n",
      "t");
  EXPECT_EQ(s.name, "two words");
  EXPECT_DOUBLE_EQ(s.duration_s, 20.0);
  ASSERT_EQ(s.keys.size(), 4u);
  EXPECT_DOUBLE_EQ(s.keys[1].pose.mouth_open, 0.9);
  EXPECT_DOUBLE_EQ(s.keys[1].pose.roll_deg, 4.0);  // carried over
  EXPECT_FALSE(s.keys[2].pose.present);
  EXPECT_TRUE(s.keys[3].pose.present);
  EXPECT_DOUBLE_EQ(s.keys[3].pose.mouth_z_mm, 520.0);
  ASSERT_EQ(s.events.size(), 7u);
  EXPECT_EQ(s.events[0].kind, io::SceneEventKind::camera_stall);
  EXPECT_DOUBLE_EQ(s.events[0].duration_s, 0.4);
  EXPECT_EQ(s.events[1].count, 3);
  EXPECT_EQ(s.events[2].count, 1);
  EXPECT_EQ(io::to_string(s.events[5].kind), "estop");
  ASSERT_EQ(s.expect.size(), 2u);
  EXPECT_EQ(s.expect[1].first, "outcome");
  EXPECT_EQ(s.expect[1].second, "face_lost   retract");
}

TEST(SceneScript, ReadRefusesWhatIsNotASmallRegularFile) {
  const auto dir = std::filesystem::temp_directory_path() / "mealassist_scene_test";
  std::filesystem::create_directories(dir);
  auto message = [](const std::string& path) {
    try {
      io::read_scene_script(path);
    } catch (const IoError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_NE(message(dir.string()).find(dir.string()), std::string::npos);
  EXPECT_NE(message(dir.string()).find("not a regular file"), std::string::npos);
  EXPECT_NE(message((dir / "missing.scene").string()).find("no such file"), std::string::npos);
  const auto big = (dir / "big.scene").string();
  {
    std::ofstream out(big);
    out << kHead << "at 0\n" << std::string(1100000, '#') << "\n";
  }
  EXPECT_NE(message(big).find("more than the 1 MB"), std::string::npos);
  const auto good = (dir / "good.scene").string();
  {
    std::ofstream out(good);
    out << kHead << "at 0\nat 1 x 4 # ok\n";
  }
  EXPECT_EQ(io::read_scene_script(good).keys.size(), 2u);
  std::filesystem::remove_all(dir);
}

TEST(SceneScript, PoseInterpolatesLinearlyAndPresenceSwitchesAtTheKey) {
  const auto s = io::parse_scene_script(
      kHead + "at 0 x 0 open 0 yaw 0\nat 2 x 10 open 1 yaw 20\nat 3 leave\nat 3 x -5\nat 6 enter\n",
      "t");
  EXPECT_DOUBLE_EQ(s.pose_at(1.0).mouth_x_mm, 5.0);
  EXPECT_DOUBLE_EQ(s.pose_at(1.0).mouth_open, 0.5);
  EXPECT_DOUBLE_EQ(s.pose_at(1.5).yaw_deg, 15.0);
  EXPECT_TRUE(s.pose_at(2.99).present);
  EXPECT_FALSE(s.pose_at(3.0).present);
  EXPECT_DOUBLE_EQ(s.pose_at(3.0).mouth_x_mm, -5.0);  // two keys at one time: a step
  EXPECT_FALSE(s.pose_at(5.9).present);
  EXPECT_TRUE(s.pose_at(6.0).present);
  EXPECT_DOUBLE_EQ(s.pose_at(-1.0).mouth_x_mm, 0.0);  // clamped
  EXPECT_DOUBLE_EQ(s.pose_at(100.0).mouth_x_mm, -5.0);
  EXPECT_DOUBLE_EQ(s.pose_at(1.0).mouth_z_mm, 500.0);  // never given: the default
}

TEST(SceneScript, EveryBuiltinScriptParsesAndHasADuration) {
  const auto names = io::builtin_scene_script_names();
  for (const char* want :
       {"meal", "face_lost", "head_down", "head_moved", "mouth_closes", "camera_stall",
        "servo_fault", "out_of_plane", "unreachable", "estop", "turn", "frame_faults"})
    EXPECT_NE(std::find(names.begin(), names.end(), want), names.end()) << want;
  for (const auto& n : names) {
    const auto s = io::builtin_scene_script(n);
    EXPECT_GT(s.duration_s, 0.0) << n;
    EXPECT_FALSE(s.expect.empty()) << n;
    EXPECT_FALSE(s.keys.empty()) << n;
  }
  EXPECT_THROW(io::builtin_scene_script("no_such_scene"), ConfigError);
  const auto meal = io::builtin_scene_script("meal");
  EXPECT_NEAR(meal.duration_s, 45.0, 5.0);
  EXPECT_NE(std::find(meal.expect.begin(), meal.expect.end(),
                      std::pair<std::string, std::string>("bites", "4")),
            meal.expect.end());
}

// ---------------------------------------------------------------------- rendering

io::SceneScript still_head(double yaw_deg, double open, double roll_deg = 0.0) {
  return io::parse_scene_script("name still\nduration 5\nat 0 x 0 y -80 z 505 open " +
                                    std::to_string(open) + " yaw " + std::to_string(yaw_deg) +
                                    " roll " + std::to_string(roll_deg) + "\n",
                                "still");
}

cv::Vec3b pixel(const cv::Mat& m, stereo::PixelPoint p) {
  return m.at<cv::Vec3b>(static_cast<int>(std::lround(p.y_px)),
                         static_cast<int>(std::lround(p.x_px)));
}

TEST(SyntheticScene, SameTimeAndSeedGiveTheSameImages) {
  io::SyntheticScene a(io::builtin_scene_script("meal"), {});
  io::SyntheticScene b(io::builtin_scene_script("meal"), {});
  cv::Mat l1, r1, l2, r2, l3, r3;
  a.render(6.0, {}, l1, r1);
  a.render(7.0, {}, l3, r3);
  b.render(6.0, {}, l2, r2);
  ASSERT_EQ(l1.size(), cv::Size(640, 480));
  ASSERT_EQ(l1.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(l1, l2, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(r1, r2, cv::NORM_INF), 0.0);
  a.render(6.0, {}, l3, r3);  // again, after another time
  EXPECT_EQ(cv::norm(l1, l3, cv::NORM_INF), 0.0);
  cv::Mat l4, r4;
  a.render(6.0 + 1.0 / 30.0, {}, l4, r4);
  EXPECT_GT(cv::norm(l1, l4, cv::NORM_L1), 0.0);  // the noise changes from frame to frame
  io::SceneConfig other;
  other.seed = 2;
  io::SyntheticScene c(io::builtin_scene_script("meal"), other);
  c.render(6.0, {}, l4, r4);
  EXPECT_GT(cv::norm(l1, l4, cv::NORM_L1), 0.0);
}

TEST(SyntheticScene, TruthMouthPixelLiesOnTheDrawnMouthInBothViews) {
  io::SceneConfig quiet;
  quiet.noise_sigma = 0.0;
  io::SyntheticScene open(still_head(0.0, 0.9), quiet);
  cv::Mat l, r;
  const io::SceneTruth t = open.render(1.0, {}, l, r);
  ASSERT_TRUE(t.face_visible);
  EXPECT_TRUE(t.mouth_open);
  EXPECT_NEAR(t.opening_ratio, 0.9 * 0.143 / 0.36, 0.01);
  EXPECT_LT(pixel(l, t.mouth_px.left)[2], 60);  // dark mouth interior
  EXPECT_LT(pixel(r, t.mouth_px.right)[2], 60);
  io::SyntheticScene closed(still_head(0.0, 0.0), quiet);
  const io::SceneTruth c = closed.render(1.0, {}, l, r);
  EXPECT_FALSE(c.mouth_open);
  EXPECT_EQ(c.opening_ratio, 0.0);
  for (const auto& [img, px] : {std::pair{l, c.mouth_px.left}, std::pair{r, c.mouth_px.right}}) {
    const cv::Vec3b above = pixel(img, {px.x_px, px.y_px - 4});  // lips: red, not skin
    EXPECT_GT(above[2], above[1] + 50);
  }
}

TEST(SyntheticScene, TriangulatedTruthPixelsGiveTheTruthMouth) {
  io::SyntheticScene scene(io::builtin_scene_script("meal"), {});
  const stereo::PinholeStereoModel model(scene.config().calib);
  for (double t_s : {0.0, 6.0, 20.0, 33.0}) {
    const io::SceneTruth t = scene.truth_at(t_s);
    const auto m = model.triangulate(t.mouth_px.left, t.mouth_px.right);
    ASSERT_TRUE(m.ok());
    EXPECT_NEAR(m.point_rig_mm.x_mm, t.mouth_rig_mm.x_mm, 0.5);
    EXPECT_NEAR(m.point_rig_mm.y_mm, t.mouth_rig_mm.y_mm, 0.5);
    EXPECT_NEAR(m.point_rig_mm.z_mm, t.mouth_rig_mm.z_mm, 0.5);
  }
}

/// Columns of the first and last non-wall pixel of row y (flat wall, no noise).
std::pair<int, int> head_span(const cv::Mat& img, int y, cv::Vec3b wall) {
  int first = -1, last = -1;
  for (int x = 0; x < img.cols; ++x)
    if (img.at<cv::Vec3b>(y, x) != wall) {
      if (first < 0) first = x;
      last = x;
    }
  return {first, last};
}

TEST(SyntheticScene, AYawChangesTheTwoViewsDifferently) {
  io::SceneConfig flat;
  flat.noise_sigma = 0.0;
  flat.background = false;
  const cv::Vec3b wall(120, 90, 70);
  // Per view: the face's width in the mouth row, and where the mouth sits in it (0..1).
  auto measure = [&](double yaw) {
    io::SyntheticScene s(still_head(yaw, 0.5), flat);
    cv::Mat l, r;
    const auto t = s.render(1.0, {}, l, r);
    const auto [l0, l1] = head_span(l, static_cast<int>(std::lround(t.mouth_px.left.y_px)), wall);
    const auto [r0, r1] = head_span(r, static_cast<int>(std::lround(t.mouth_px.right.y_px)), wall);
    EXPECT_GT(l0, 0);
    EXPECT_GT(r0, 0);
    return std::array<double, 4>{double(l1 - l0), double(r1 - r0),
                                 (t.mouth_px.left.x_px - l0) / (l1 - l0),
                                 (t.mouth_px.right.x_px - r0) / (r1 - r0)};
  };
  const auto front = measure(0.0), turned = measure(25.0);
  // Frontal: the two views are mirror images of each other (same width, the mouth as far
  // from the left edge in one as from the right edge in the other), and not one picture at
  // two offsets: each camera sees the mouth off the silhouette's middle (parallax).
  EXPECT_NEAR(front[0], front[1], 3.0);
  EXPECT_NEAR(front[2] + front[3], 1.0, 0.03);
  EXPECT_GT(front[2] - front[3], 0.1);
  // Turned: the face's width differs between the views (foreshortening), and the mirror
  // symmetry is gone.
  EXPECT_GT(std::abs(turned[0] - turned[1]), std::abs(front[0] - front[1]) + 4.0);
  EXPECT_GT(std::abs(turned[2] + turned[3] - 1.0), 0.1);
  std::printf(
      "face width left/right px: frontal %.0f/%.0f, yaw 25: %.0f/%.0f; mouth place "
      "%.3f/%.3f -> %.3f/%.3f\n",
      front[0], front[1], turned[0], turned[1], front[2], front[3], turned[2], turned[3]);
}

// ---------------------------------------------------------------------- spoon

/// The arm in the plane y = -80 with the spoon's tip at `tip` pointing along +Z.
io::SpoonPose spoon_at(CameraPointMm tip) {
  io::SpoonPose s;
  s.present = true;
  const double y = tip.y_mm;
  s.points = {
      {180.0, y, 150.0}, {150.0, y, tip.z_mm - 200.0}, {tip.x_mm, y, tip.z_mm - 130.0}, tip};
  return s;
}

TEST(SyntheticScene, SpoonIsDrawnInFrontAndHiddenInsideTheMouth) {
  io::SceneConfig quiet;
  quiet.noise_sigma = 0.0;
  io::SyntheticScene scene(still_head(0.0, 0.9), quiet);
  cv::Mat l0, r0, l1, r1;
  const auto t = scene.render(1.0, {}, l0, r0);
  const auto& m = t.mouth_rig_mm;
  // At the stand-off point: the spoon covers part of the lower face.
  scene.render(1.0, spoon_at({m.x_mm, m.y_mm, m.z_mm - 40.0}), l1, r1);
  EXPECT_GT(cv::countNonZero(cv::Mat(l0 != l1).reshape(1)), 500);
  EXPECT_GT(cv::countNonZero(cv::Mat(r0 != r1).reshape(1)), 500);
  // Deep in the mouth: the bowl is behind the lips. Probe a point of the bowl 8 mm beside
  // the spoon's axis (on the side away from the handle as each camera sees it).
  const stereo::PinholeStereoModel model(scene.config().calib);
  const auto probe = [&](double side_mm, double z_mm) {
    return model.project({m.x_mm + side_mm, m.y_mm, z_mm});
  };
  scene.render(1.0, spoon_at({m.x_mm, m.y_mm, m.z_mm + 40.0}), l1, r1);
  const auto inside_l = probe(8.0, m.z_mm + 15.0).left, inside_r = probe(-8.0, m.z_mm + 15.0).right;
  EXPECT_EQ(pixel(l1, inside_l), pixel(l0, inside_l));
  EXPECT_EQ(pixel(r1, inside_r), pixel(r0, inside_r));
  // The same point of the bowl at the stand-off is drawn: metal grey over the face.
  scene.render(1.0, spoon_at({m.x_mm, m.y_mm, m.z_mm - 40.0}), l1, r1);
  const auto front_l = probe(8.0, m.z_mm - 65.0).left, front_r = probe(-8.0, m.z_mm - 65.0).right;
  for (const cv::Vec3b& v : {pixel(l1, front_l), pixel(r1, front_r)}) {
    EXPECT_LE(v[2], v[0]);  // R <= B: metal, not skin
    EXPECT_GT(v[0], 40);
  }
  EXPECT_NE(pixel(l1, front_l), pixel(l0, front_l));
  // A spoon pose must have its four points.
  io::SpoonPose bad;
  bad.present = true;
  EXPECT_THROW(scene.render(1.0, bad, l1, r1), ConfigError);
}

// ---------------------------------------------------------------------- the detector

struct ViewErrors {
  double mouth_px = 0.0;      // largest |detected - truth| of the mouth centre, both views
  double disparity_px = 0.0;  // largest |detected - true| disparity
  bool found = false;
};

ViewErrors detect_both(vision::Detector& left_det, vision::Detector& right_det, const cv::Mat& l,
                       const cv::Mat& r, const io::SceneTruth& t) {
  ViewErrors e;
  const auto& dl = left_det.detect(io::view_of(l));
  const auto& dr = right_det.detect(io::view_of(r));
  const auto good = [](const vision::DetectionResult& d) {
    return d.face_found && d.shape_found &&
           (d.reason == vision::Reason::ok || d.reason == vision::Reason::mouth_closed);
  };
  e.found = good(dl) && good(dr);
  if (!e.found) return e;
  const auto ml = vision::derive(dl.shape).mouth, mr = vision::derive(dr.shape).mouth;
  e.mouth_px = std::max(std::hypot(ml.x - t.mouth_px.left.x_px, ml.y - t.mouth_px.left.y_px),
                        std::hypot(mr.x - t.mouth_px.right.x_px, mr.y - t.mouth_px.right.y_px));
  e.disparity_px = std::abs((ml.x - mr.x) - (t.mouth_px.left.x_px - t.mouth_px.right.x_px));
  return e;
}

// The learned alignment is not exact on the rendered face (seen 13 deg off-axis by each camera,
// with noise and a textured wall): per frame the mouth centre is within 8 px and the disparity
// within 5 px, on average within 4 px and 2 px (docs/scene.md has the measured figures).
TEST(SyntheticScene, DefaultDetectorFindsTheFaceAndMouthInBothViewsOfTheMeal) {
  io::SyntheticScene scene(io::builtin_scene_script("meal"), {});
  vision::Detector left_det(vision::DetectorConfig::defaults());
  vision::Detector right_det(vision::DetectorConfig::defaults());
  cv::Mat l, r;
  double worst_mouth = 0.0, worst_disparity = 0.0, sum_mouth = 0.0, sum_disparity = 0.0;
  const std::vector<double> times{1.2, 3.0, 6.0, 7.5, 11.0, 15.0, 19.5, 24.0, 29.0, 33.0, 40.0};
  for (double t_s : times) {
    const auto t = scene.render(t_s, {}, l, r);
    ASSERT_TRUE(t.face_visible);
    const ViewErrors e = detect_both(left_det, right_det, l, r, t);
    ASSERT_TRUE(e.found) << "t = " << t_s;
    EXPECT_LT(e.mouth_px, 8.0) << "t = " << t_s;
    EXPECT_LT(e.disparity_px, 5.0) << "t = " << t_s;
    worst_mouth = std::max(worst_mouth, e.mouth_px);
    worst_disparity = std::max(worst_disparity, e.disparity_px);
    sum_mouth += e.mouth_px;
    sum_disparity += e.disparity_px;
  }
  const double n = static_cast<double>(times.size());
  EXPECT_LT(sum_mouth / n, 4.0);
  EXPECT_LT(sum_disparity / n, 2.0);
  std::printf(
      "meal frames: mouth error mean %.2f worst %.2f px, disparity error mean %.2f worst %.2f px\n",
      sum_mouth / n, worst_mouth, sum_disparity / n, worst_disparity);
}

TEST(SyntheticScene, DefaultDetectorFindsTheFaceWithTheSpoonAtTheStandOff) {
  io::SyntheticScene scene(io::builtin_scene_script("meal"), {});
  vision::Detector left_det(vision::DetectorConfig::defaults());
  vision::Detector right_det(vision::DetectorConfig::defaults());
  cv::Mat l, r;
  for (double t_s : {6.0, 24.0}) {
    const auto m = scene.truth_at(t_s).mouth_rig_mm;
    const auto t = scene.render(t_s, spoon_at({m.x_mm, m.y_mm, m.z_mm - 40.0}), l, r);
    const ViewErrors e = detect_both(left_det, right_det, l, r, t);
    ASSERT_TRUE(e.found) << "t = " << t_s;
    EXPECT_LT(e.mouth_px, 10.0) << "t = " << t_s;
    std::printf(
        "spoon at the stand-off, t = %.1f s: mouth error %.2f px, disparity error %.2f px\n", t_s,
        e.mouth_px, e.disparity_px);
  }
}

TEST(SyntheticScene, RenderCostPerPair) {
  io::SyntheticScene scene(io::builtin_scene_script("meal"), {});
  cv::Mat l, r;
  const auto m = scene.truth_at(6.0).mouth_rig_mm;
  const io::SpoonPose spoon = spoon_at({m.x_mm, m.y_mm, m.z_mm - 40.0});
  scene.render(0.0, spoon, l, r);  // warm
  const int frames = 90;
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < frames; ++i) scene.render(4.0 + i / 30.0, spoon, l, r);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count() /
      frames;
  std::printf("render cost: %.2f ms per 640x480 pair (head, wall, arm and spoon, noise)\n", ms);
  EXPECT_LT(ms, 60.0);  // loose: also holds in unoptimised and sanitizer builds
}

}  // namespace
