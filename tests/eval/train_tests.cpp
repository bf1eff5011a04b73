// Training the default preset's face alignment (eval/train.hpp): the mirror map, option and
// input checks, and a small real training run (skipped when ../shared/data is absent).
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <string>
#include <vector>

#include "common/temp_dir.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/eval/train.hpp"
#include "mealassist/io/align_model_file.hpp"
#include "mealassist/io/synthetic_face.hpp"
#include "mealassist/vision/align.hpp"

namespace {

namespace fs = std::filesystem;
using namespace mealassist;
using eval::kMirror68;
using eval::TrainOptions;
using eval::TrainSummary;

void quiet(const std::string&) {}

/// The ConfigError message of training with `o` ("" when it does not throw one).
std::string config_error(const TrainOptions& o) {
  TrainSummary s;
  try {
    (void)eval::train_alignment(o, s, quiet);
  } catch (const ConfigError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("other exception: ") + e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& what) {
  return s.find(what) != std::string::npos;
}

TEST(Mirror68, IsAnInvolutionOfAllSixtyEightPoints) {
  std::array<int, 68> seen{};
  for (int k = 0; k < 68; ++k) {
    const int m = kMirror68[static_cast<std::size_t>(k)];
    ASSERT_GE(m, 0);
    ASSERT_LT(m, 68);
    EXPECT_EQ(kMirror68[static_cast<std::size_t>(m)], k) << k;
    ++seen[static_cast<std::size_t>(m)];
  }
  for (int k = 0; k < 68; ++k) EXPECT_EQ(seen[static_cast<std::size_t>(k)], 1) << k;
}

TEST(Mirror68, SwapsLeftAndRightAndKeepsTheMidline) {
  const auto pair = [](int a, int b) {
    EXPECT_EQ(kMirror68[static_cast<std::size_t>(a)], b) << a;
    EXPECT_EQ(kMirror68[static_cast<std::size_t>(b)], a) << b;
  };
  pair(36, 45);  // outer eye corners
  pair(39, 42);  // inner eye corners
  pair(48, 54);  // mouth corners
  pair(31, 35);  // nose base
  pair(0, 16);   // jaw ends
  pair(17, 26);  // brow ends
  pair(60, 64);  // inner mouth corners
  for (int k : {8, 27, 28, 29, 30, 33, 51, 57, 62, 66})
    EXPECT_EQ(kMirror68[static_cast<std::size_t>(k)], k) << k;  // chin, nose, lip midline
}

TEST(Mirror68, MirroringAShapeMirrorsItsDerivedPoints) {
  // Any shape, mirrored (x -> W - x, points renumbered): its nostrils, eyes and mouth land
  // where the mirror puts them; mirrored twice it is the shape again.
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(0, 600);
  vision::Shape68 s;
  for (auto& p : s) p = {u(rng), u(rng)};
  const auto mirror = [](const vision::Shape68& in) {
    vision::Shape68 out;
    for (std::size_t k = 0; k < 68; ++k) {
      const vision::PointF p = in[static_cast<std::size_t>(kMirror68[k])];
      out[k] = {640 - p.x, p.y};
    }
    return out;
  };
  const vision::Shape68 r = mirror(s), rr = mirror(r);
  for (std::size_t k = 0; k < 68; ++k) {
    EXPECT_NEAR(rr[k].x, s[k].x, 1e-9) << k;  // 640 - (640 - x) rounds
    EXPECT_DOUBLE_EQ(rr[k].y, s[k].y) << k;
  }
  const auto a = vision::derive(s), b = vision::derive(r);
  EXPECT_NEAR(b.nostril_left.x, 640 - a.nostril_right.x, 1e-9);
  EXPECT_NEAR(b.nostril_left.y, a.nostril_right.y, 1e-9);
  EXPECT_NEAR(b.nostril_right.x, 640 - a.nostril_left.x, 1e-9);
  EXPECT_NEAR(b.nostril_mid.x, 640 - a.nostril_mid.x, 1e-9);
  EXPECT_NEAR(b.eye_left.x, 640 - a.eye_right.x, 1e-9);
  EXPECT_NEAR(b.eye_right.y, a.eye_left.y, 1e-9);
  EXPECT_NEAR(b.mouth.x, 640 - a.mouth.x, 1e-9);
  EXPECT_NEAR(b.mouth.y, a.mouth.y, 1e-9);
  EXPECT_NEAR(b.gap_ratio, a.gap_ratio, 1e-12);
}

// The open-mouth weight of the lip trees' training: once up to a ratio of 0.15 and for an
// unknown ratio, then a linear ramp to the weight at 0.30, held above.
TEST(LipCopies, RampFromOnceAt015ToTheWeightAt030) {
  for (const double r : {0.0, 0.1, 0.15, 0.5, std::nan("")})
    EXPECT_EQ(eval::lip_copies(r, 1), 1) << r;
  EXPECT_EQ(eval::lip_copies(0.0, 4), 1);
  EXPECT_EQ(eval::lip_copies(0.15, 4), 1);
  EXPECT_EQ(eval::lip_copies(0.20, 4), 2);  // a third of the way: 1 + 1
  EXPECT_EQ(eval::lip_copies(0.25, 4), 3);
  EXPECT_EQ(eval::lip_copies(0.30, 4), 4);
  EXPECT_EQ(eval::lip_copies(0.80, 4), 4);
  EXPECT_EQ(eval::lip_copies(std::nan(""), 4), 1);
  EXPECT_EQ(eval::lip_copies(0.225, 9), 5);
}

// The drawn faces' lips: opened to the drawn ratio, closed to 0, on a turned mouth; the
// corners, the mouth centre and the other 48 points stay.
TEST(OpenLips, GivesTheRatioAndKeepsTheCornersAndTheMouthCentre) {
  const vision::Shape68 mean =
      vision::place_mean_shape(vision::AlignModel::builtin(), vision::Window{320, 240, 300});
  for (const double roll : {0.0, 0.5}) {
    vision::Shape68 base = mean;
    for (vision::PointF& p : base) {  // turned about (320, 240)
      const double x = p.x - 320, y = p.y - 240;
      p = {320 + std::cos(roll) * x - std::sin(roll) * y,
           240 + std::sin(roll) * x + std::cos(roll) * y};
    }
    for (const double ratio : {0.0, 0.12, 0.35}) {
      vision::Shape68 s = base;
      eval::open_lips(s, ratio);
      EXPECT_NEAR(vision::derive(s).gap_ratio, ratio, 0.01) << roll << " " << ratio;
      EXPECT_NEAR(vision::derive(s).mouth.x, vision::derive(base).mouth.x, 1e-9);
      EXPECT_NEAR(vision::derive(s).mouth.y, vision::derive(base).mouth.y, 1e-9);
      for (std::size_t k : {48u, 54u, 60u, 64u, 30u, 8u}) {
        EXPECT_EQ(s[k].x, base[k].x) << k;
        EXPECT_EQ(s[k].y, base[k].y) << k;
      }
      // Opened across the mouth: the lower lip's midpoint below the upper one's, in the face's
      // own frame.
      const double down =
          -std::sin(roll) * (s[66].x - s[62].x) + std::cos(roll) * (s[66].y - s[62].y);
      EXPECT_NEAR(down, ratio * std::hypot(s[54].x - s[48].x, s[54].y - s[48].y), 1.0);
    }
  }
  vision::Shape68 same = mean;
  eval::open_lips(same, std::nan(""));
  EXPECT_EQ(same[62].y, mean[62].y);
}

// A drawn face's training points: the mouth on the drawn mouth centre (the fit's residual is
// not left there: the lip trees learnt it), the lips at the drawn opening, on turned and raised
// faces. A similarity cannot match the drawn proportions exactly: the eyes are within a quarter
// of their distance of the drawn pupils (measured: up to 0.21).
TEST(DrawnFacePoints, PutTheMouthOnTheDrawnMouthAndTheLipsAtTheDrawnOpening) {
  const vision::AlignModel& m = vision::AlignModel::builtin();
  for (const double tilt : {0.0, 25.0}) {
    for (const double pitch : {-15.0, 30.0}) {
      io::SyntheticFaceParams p;
      p.tilt_deg = tilt;
      p.pitch_deg = pitch;
      p.mouth_open = 0.7;
      const io::SyntheticFaceTruth t = io::render_synthetic_face(p, cv::Size(640, 480)).truth;
      const vision::Shape68 s = eval::drawn_face_points(m.mean_shape, t);
      const vision::ShapePoints d = vision::derive(s);
      EXPECT_NEAR(d.mouth.x, t.mouth_centre.x, 1e-9) << tilt << " " << pitch;
      EXPECT_NEAR(d.mouth.y, t.mouth_centre.y, 1e-9) << tilt << " " << pitch;
      EXPECT_NEAR(d.gap_ratio, t.opening_ratio, 0.01) << tilt << " " << pitch;
      const double eyes = std::hypot(t.eye_right.x - t.eye_left.x, t.eye_right.y - t.eye_left.y);
      EXPECT_LT(std::hypot(d.eye_left.x - t.eye_left.x, d.eye_left.y - t.eye_left.y), 0.25 * eyes);
      EXPECT_LT(std::hypot(d.eye_right.x - t.eye_right.x, d.eye_right.y - t.eye_right.y),
                0.25 * eyes);
    }
  }
}

TEST(TrainAlignment, BadOptionsThrowAConfigErrorNamingThem) {
  const auto bad = [](auto edit, const char* name) {
    TrainOptions o;
    edit(o);
    const std::string e = config_error(o);
    EXPECT_TRUE(contains(e, name)) << name << ": '" << e << "'";
  };
  bad([](TrainOptions& o) { o.stages = 0; }, "--stages");
  bad([](TrainOptions& o) { o.stages = -1; }, "--stages");
  bad([](TrainOptions& o) { o.stages = 17; }, "--stages");
  bad([](TrainOptions& o) { o.starts = 0; }, "--starts");
  bad([](TrainOptions& o) { o.ridge = 0.0; }, "--ridge");
  bad([](TrainOptions& o) { o.ridge = -0.5; }, "--ridge");
  bad([](TrainOptions& o) { o.ridge = std::nan(""); }, "--ridge");
  bad([](TrainOptions& o) { o.keep_faces = 0.0; }, "--keep-faces");
  bad([](TrainOptions& o) { o.keep_faces = 1.0; }, "--keep-faces");
  bad([](TrainOptions& o) { o.keep_faces = 1.5; }, "--keep-faces");
  bad([](TrainOptions& o) { o.keep_faces = -0.1; }, "--keep-faces");
  bad([](TrainOptions& o) { o.keep_faces = std::nan(""); }, "--keep-faces");
  bad([](TrainOptions& o) { o.tree_levels = 33; }, "--tree-levels");
  bad(
      [](TrainOptions& o) {
        o.tree_levels = 2;
        o.trees = 0;
      },
      "--trees");
  bad([](TrainOptions& o) { o.tree_depth = 9; }, "--tree-depth");
  bad([](TrainOptions& o) { o.tree_pool = 1; }, "--tree-pool");
  bad([](TrainOptions& o) { o.tree_starts = 7; }, "--tree-starts");  // more than --starts (6)
  bad([](TrainOptions& o) { o.tree_nu = 0.0; }, "--tree-nu");
  bad([](TrainOptions& o) { o.threads = 0; }, "--threads");
  bad([](TrainOptions& o) { o.opening_patch = 30; }, "--opening-patch");  // not a multiple of 4
  bad([](TrainOptions& o) { o.opening_patch = 68; }, "--opening-patch");
  bad([](TrainOptions& o) { o.opening_scale = 0.1; }, "--opening-scale");
  bad([](TrainOptions& o) { o.opening_scale = std::nan(""); }, "--opening-scale");
  bad([](TrainOptions& o) { o.opening_ridge = 0.0; }, "--opening-ridge");
  bad([](TrainOptions& o) { o.gate_keep = 0.0; }, "--gate-keep");
  bad([](TrainOptions& o) { o.gate_keep = 1.5; }, "--gate-keep");
  bad([](TrainOptions& o) { o.gate_keep = std::nan(""); }, "--gate-keep");
  bad([](TrainOptions& o) { o.scan_gates = -1; }, "--scan-gates");
  bad([](TrainOptions& o) { o.scan_gates = 9; }, "--scan-gates");
  bad([](TrainOptions& o) { o.lip_levels = 33; }, "--lip-levels");
  bad([](TrainOptions& o) { o.lip_levels = -1; }, "--lip-levels");
  bad([](TrainOptions& o) { o.lip_trees = 0; }, "--lip-trees");
  bad([](TrainOptions& o) { o.lip_oversampling = 0; }, "--lip-oversampling");
  bad([](TrainOptions& o) { o.lip_open_weight = 0; }, "--lip-open-weight");
  bad([](TrainOptions& o) { o.lip_open_weight = 21; }, "--lip-open-weight");
  bad([](TrainOptions& o) { o.opening_open_weight = 0; }, "--opening-open-weight");
  bad([](TrainOptions& o) { o.lip_scale = 0.4; }, "--lip-scale");
  bad([](TrainOptions& o) { o.lip_scale = std::nan(""); }, "--lip-scale");
  bad([](TrainOptions& o) { o.opening_trees.trees = -1; }, "--opening-trees");
  bad([](TrainOptions& o) { o.opening_trees.depth = 0; }, "--opening-tree-depth");
  bad([](TrainOptions& o) { o.opening_trees.subsample = 1.5; }, "--opening-tree-subsample");
  bad([](TrainOptions& o) { o.opening_trees.raise = -0.1; }, "--opening-tree-raise");
  bad([](TrainOptions& o) { o.leaf_components = 136; }, "--leaf-components");
  bad([](TrainOptions& o) { o.leaf_components = -1; }, "--leaf-components");
  bad([](TrainOptions& o) { o.lip_leaf_components = 40; }, "--lip-leaf-components");
}

class TrainFolder : public mealassist::test::TempDirTest {
 protected:
  TrainFolder() : TempDirTest("train") {}

  /// n drawn faces with 68 points each (300-W .pts, 1-based).
  void write_faces(int n) {
    for (int i = 0; i < n; ++i) {
      io::SyntheticFaceParams p;
      p.centre_x_px = 300 + 10 * i;
      p.mouth_open = i % 2 ? 1.0 : 0.0;
      const auto f = io::render_synthetic_face(p);
      const std::string stem = (dir_ / ("face" + std::to_string(i))).string();
      ASSERT_TRUE(cv::imwrite(stem + ".png", f.bgr));
      // 68 points on an ellipse inside the face (only their box matters here).
      std::ofstream pts(stem + ".pts");
      pts << "version: 1\nn_points: 68\n{\n";
      for (int k = 0; k < 68; ++k) {
        const double a = 2 * M_PI * k / 68.0;
        pts << p.centre_x_px + 80 * std::cos(a) + 1 << " " << 240 + 100 * std::sin(a) + 1 << "\n";
      }
      pts << "}\n";
    }
  }
};

TEST_F(TrainFolder, TooFewFacesThrowAConfigErrorCountingThem) {
  write_faces(5);
  TrainOptions o;
  o.datasets = {dir_};
  o.negatives = {dir_ / "face0.png"};
  const std::string e = config_error(o);
  EXPECT_TRUE(contains(e, "only 5 colour faces")) << e;
  EXPECT_TRUE(contains(e, ">= 20")) << e;
  // --limit takes fewer still.
  o.limit = 2;
  EXPECT_TRUE(contains(config_error(o), "only 2 colour faces")) << config_error(o);
}

// A face whose box is far larger than its photo (broken annotation: its crop would not fit in
// memory) is left out by name, not counted and not fatal.
TEST_F(TrainFolder, AFaceWithABrokenBoxIsLeftOutByName) {
  write_faces(5);
  ASSERT_TRUE(cv::imwrite((dir_ / "huge.png").string(),
                          cv::Mat(480, 640, CV_8UC3, cv::Scalar(60, 90, 160))));
  {
    std::ofstream pts(dir_ / "huge.pts");
    for (int k = 0; k < 68; ++k)
      pts << 320 + 90000 * std::cos(2 * M_PI * k / 68.0) << " "
          << 240 + 90000 * std::sin(2 * M_PI * k / 68.0) << "\n";
  }
  TrainOptions o;
  o.datasets = {dir_};
  o.negatives = {dir_ / "face0.png"};
  TrainSummary sum;
  try {
    (void)eval::train_alignment(o, sum, quiet);
    ADD_FAILURE() << "no error for 5 faces";
  } catch (const ConfigError& e) {
    EXPECT_TRUE(contains(e.what(), "only 5 colour faces")) << e.what();
  }
  bool named = false;
  for (const auto& s : sum.skipped)
    named = named || (contains(s, "huge") && contains(s, "does not fit"));
  EXPECT_TRUE(named);
}

TEST_F(TrainFolder, AMissingDatasetFolderThrowsAnIoErrorNamingIt) {
  TrainOptions o;
  o.datasets = {dir_ / "no_such_folder"};
  TrainSummary s;
  try {
    (void)eval::train_alignment(o, s, quiet);
    FAIL() << "no throw";
  } catch (const IoError& e) {
    EXPECT_TRUE(contains(e.what(), (dir_ / "no_such_folder").string())) << e.what();
  }
}

/// Options for a small real run: 40 faces of the mouth-open set, three OpenCV sample photos as
/// face-free images. Returns what is missing ("" when all is there).
std::string small_real_run(TrainOptions& o) {
  const fs::path helen = fs::path(MEALASSIST_SHARED_DATA) / "helen_mouth_open_fantopop";
  if (!fs::exists(helen)) return "shared data absent: " + helen.string();
  const fs::path samples(MEALASSIST_OPENCV_SAMPLES);
  o.datasets = {helen};
  for (const char* f : {"aloeL.jpg", "box_in_scene.png", "cards.png"}) {
    if (!fs::exists(samples / f)) return "OpenCV sample photo absent: " + (samples / f).string();
    o.negatives.push_back(samples / f);
  }
  o.limit = 40;
  o.lip_levels = 0;  // the lip trees: TreesAfterTheStagesLowerTheErrorAndRoundTrip
  return "";
}

/// small_real_run with small 68-point trees (2 levels of 10 trees of depth 2) and a face score
/// without parts: a base model for the refit tests, trained in seconds.
std::string small_tree_run(TrainOptions& o) {
  if (std::string absent = small_real_run(o); !absent.empty()) return absent;
  o.synthetic = 20;
  o.stages = 2;
  o.tree_levels = 2;
  o.trees = 10;
  o.tree_depth = 2;
  o.tree_oversampling = 2;
  o.face_parts = false;
  return "";
}

/// One level of 5 lip trees with one start per window, no opening trees: enough to count the
/// lip trees' training windows.
void tiny_lip_trees(TrainOptions& o) {
  o.lip_levels = 1;
  o.lip_trees = 5;
  o.lip_oversampling = 1;
  o.opening_trees.trees = 0;
}

// --lip-open-weight: the wide-open mouths with human points (afw's) count several times in the
// lip trees' training, the others once.
TEST(TrainAlignment, WideOpenHumanLabelledMouthsCountSeveralTimesInTheLipTrees) {
  TrainOptions o;
  if (const std::string absent = small_tree_run(o); !absent.empty()) GTEST_SKIP() << absent;
  const fs::path afw = fs::path(MEALASSIST_SHARED_DATA) / "afw_300w";
  if (!fs::exists(afw)) GTEST_SKIP() << "shared data absent: " << afw.string();
  o.datasets = {afw};
  o.limit = 60;
  o.synthetic = 0;
  tiny_lip_trees(o);
  o.lip_open_weight = 4;
  TrainSummary sum;
  (void)eval::train_alignment(o, sum, quiet);
  EXPECT_GE(sum.lip_mouths, 20);
  EXPECT_GT(sum.lip_mouths_weighted, sum.lip_mouths);
  EXPECT_LE(sum.lip_mouths_weighted, 4 * sum.lip_mouths);
}

// --lip-machine-points 0: the mouth-open set's points (dlib's) are left out of the lip trees'
// training; the drawn faces' mouths stay.
TEST(TrainAlignment, LipTreesLeaveOutPointsAProgramGaveWhenAsked) {
  TrainOptions o;
  if (const std::string absent = small_tree_run(o); !absent.empty()) GTEST_SKIP() << absent;
  tiny_lip_trees(o);
  TrainSummary all;
  (void)eval::train_alignment(o, all, quiet);
  o.lip_machine_points = false;
  TrainSummary human;
  (void)eval::train_alignment(o, human, quiet);
  EXPECT_GE(human.lip_mouths, 20);
  // The same crops and starts: the drawn faces' windows only (at most tree_starts each of the
  // 20 drawn faces), where the first run also had the photographed faces'.
  EXPECT_LE(human.lip_mouths, o.tree_starts * o.synthetic);
  EXPECT_GT(all.lip_mouths, human.lip_mouths + 20);
}

// A small real run: 40 faces of the mouth-open set (mirrored), three OpenCV sample photos as
// face-free images. Checks what training promises, not how good the model is.
TEST(TrainAlignment, TrainsOnRealFacesWithFallingStageErrorsAndARoundTrippingModel) {
  TrainOptions o;
  if (const std::string absent = small_real_run(o); !absent.empty()) GTEST_SKIP() << absent;
  o.stages = 3;
  o.tree_levels = 0;  // the linear stages alone (the trees: the next test)
  o.face_parts = false;
  TrainSummary sum;
  std::vector<std::string> log;
  const vision::AlignModel m =
      eval::train_alignment(o, sum, [&](const std::string& line) { log.push_back(line); });
  EXPECT_FALSE(log.empty());
  EXPECT_GE(sum.faces, 20);
  EXPECT_LE(sum.faces, 40);
  EXPECT_GE(sum.samples, 2 * sum.faces);  // mirrored (plus any augmented copies)
  EXPECT_GT(sum.starts, sum.samples);
  ASSERT_EQ(m.stages.size(), 3u);
  ASSERT_EQ(sum.stage_error.size(), 3u);
  for (std::size_t k = 0; k < sum.stage_error.size(); ++k) {
    EXPECT_TRUE(std::isfinite(sum.stage_error[k])) << k;
    if (k > 0) {
      EXPECT_LT(sum.stage_error[k], sum.stage_error[k - 1]) << "stage " << k + 1;
    }
  }
  EXPECT_GT(sum.face_pos, 0);
  EXPECT_GT(sum.face_neg, 0);
  // The threshold lets about keep_faces of the aligned training faces through, and fewer of
  // the non-faces.
  EXPECT_NEAR(sum.face_pos_pass, o.keep_faces, 0.02);
  EXPECT_LT(sum.face_neg_pass, sum.face_pos_pass);
  EXPECT_GE(sum.open_samples, 20);
  EXPECT_GT(sum.open_train_accuracy, 0.5);
  // Two scan gates (the default): through both, about gate_keep x gate_keep of the crops with
  // a good scan window keep one, and far fewer bad windows get through.
  ASSERT_EQ(m.scan_gate.size(), 2u);
  EXPECT_GT(sum.gate_crops, 0);
  EXPECT_LT(sum.gate_bad_pass, 0.8);
  EXPECT_LT(sum.gate_free_pass, 0.8);
  // What is written reads back, bit for bit.
  const auto bytes = m.serialize();
  const vision::AlignModel back = vision::AlignModel::parse(bytes);
  EXPECT_EQ(back.serialize(), bytes);
  EXPECT_EQ(back.stages.size(), m.stages.size());
  EXPECT_EQ(back.face_threshold, static_cast<double>(static_cast<float>(m.face_threshold)));
}

// --scan-gates 0: no gates; more gates than global stages: one per global stage.
TEST(TrainAlignment, ScanGatesFollowTheirOption) {
  TrainOptions o;
  if (const std::string absent = small_real_run(o); !absent.empty()) GTEST_SKIP() << absent;
  o.limit = 25;
  o.stages = 1;
  o.tree_levels = 0;
  o.face_parts = false;
  o.synthetic = 0;
  o.scan_gates = 0;
  TrainSummary s0;
  EXPECT_FALSE(eval::train_alignment(o, s0, quiet).has_scan_gate());
  EXPECT_EQ(s0.gate_crops, 0);
  o.scan_gates = 3;
  TrainSummary s1;
  const vision::AlignModel m = eval::train_alignment(o, s1, quiet);
  EXPECT_EQ(m.scan_gate.size(), 1u);  // one global stage
  EXPECT_NO_THROW(m.check());
  EXPECT_GT(s1.gate_crops, 20);
  EXPECT_GE(s1.gate_crop_pass, 0.98);  // --gate-keep 0.99 of them (those just below drop)
  // --gate-keep 0.75: about a quarter of the crops lose their last good window at the gate.
  o.gate_keep = 0.75;
  TrainSummary s2;
  const vision::AlignModel m2 = eval::train_alignment(o, s2, quiet);
  ASSERT_EQ(m2.scan_gate.size(), 1u);
  EXPECT_NEAR(s2.gate_crop_pass, 0.75, 0.05);
  EXPECT_LT(s2.gate_bad_pass, s1.gate_bad_pass);  // a stricter gate lets fewer bad windows by
}

// The same with regression trees after two stages and the face score's parts.
TEST(TrainAlignment, TreesAfterTheStagesLowerTheErrorAndRoundTrip) {
  TrainOptions o;
  if (const std::string absent = small_real_run(o); !absent.empty()) GTEST_SKIP() << absent;
  o.synthetic = 20;
  o.stages = 2;
  o.tree_levels = 4;
  o.trees = 25;
  o.tree_depth = 3;
  o.tree_nu = 0.3;
  o.tree_oversampling = 4;
  o.face_parts = true;
  o.lip_levels = 3;
  o.lip_trees = 20;
  o.lip_oversampling = 3;
  o.lip_scale = 1.4;
  TrainSummary sum;
  const vision::AlignModel m = eval::train_alignment(o, sum, [](const std::string&) {});
  // The lip trees: as asked, and the lip points nearer the truth after them (training).
  ASSERT_EQ(m.lips.size(), 3u);
  for (const vision::ErtLevel& lv : m.lips) {
    EXPECT_EQ(lv.trees(), 20u);
    EXPECT_EQ(lv.depth, 3);
    for (std::uint8_t a : lv.anchor) EXPECT_LT(a, vision::kLipPoints);
  }
  EXPECT_EQ(m.lip_scale, 1.4);
  EXPECT_GT(sum.lip_error_before, 0.0);
  EXPECT_LT(sum.lip_error_after, sum.lip_error_before);
  ASSERT_EQ(m.stages.size(), 2u);
  ASSERT_EQ(m.ert.size(), 4u);
  for (const vision::ErtLevel& lv : m.ert) {
    EXPECT_EQ(lv.trees(), 25u);
    EXPECT_EQ(lv.depth, 3);
    EXPECT_EQ(lv.pool(), 400u);
    EXPECT_EQ(lv.components, o.leaf_components);  // the leaves in a basis, by default
  }
  for (const vision::ErtLevel& lv : m.lips) EXPECT_EQ(lv.components, o.lip_leaf_components);
  EXPECT_EQ(m.face_parts, 1);
  EXPECT_EQ(m.face.rows, vision::face_input_length(m) + 1);
  ASSERT_EQ(sum.stage_error.size(), 3u);  // two stages, then the trees
  EXPECT_LT(sum.stage_error[2], sum.stage_error[1]);
  EXPECT_NO_THROW(m.check());
  const auto bytes = m.serialize();
  const vision::AlignModel back = vision::AlignModel::parse(bytes);
  EXPECT_EQ(back.serialize(), bytes);
  EXPECT_EQ(back.lips.size(), 3u);
  // The model aligns alike after the round trip (its mean shapes are stored as float32).
  const auto f = io::render_synthetic_face(io::SyntheticFaceParams{});
  const vision::RgbView v{f.bgr.data, f.bgr.cols, f.bgr.rows, f.bgr.step[0],
                          vision::ChannelOrder::bgr};
  vision::AlignScratch s1, s2;
  s1.reserve(m);
  s2.reserve(back);
  vision::Shape68 a, b;
  ASSERT_TRUE(vision::align(v, m, {320, 240, 300}, s1, a));
  ASSERT_TRUE(vision::align(v, back, {320, 240, 300}, s2, b));
  double d = 0;
  for (std::size_t k = 0; k < 68; ++k) d += std::hypot(a[k].x - b[k].x, a[k].y - b[k].y) / 68;
  EXPECT_LT(d, 0.5);
}

// Refitting the open score: the model's stages, trees and face score stay as they were; the
// open score is trained again, here with the lip points' shape added.
TEST(TrainAlignment, RefitOpenKeepsTheModelAndRetrainsOnlyTheOpenScore) {
  TrainOptions o;  // small trees: that they are kept is checked too
  if (const std::string absent = small_tree_run(o); !absent.empty()) GTEST_SKIP() << absent;
  o.open_shape = false;
  TrainSummary sum;
  const vision::AlignModel base = eval::train_alignment(o, sum, quiet);
  ASSERT_EQ(base.open_shape, 0);
  const fs::path file =
      fs::temp_directory_path() / ("mealassist_refit_" + std::to_string(::getpid()) + ".bin");
  eval::write_align_model(base, file);
  const vision::AlignModel stored = io::read_align_model(file);
  TrainOptions r = o;
  r.refit_open = file;
  r.open_shape = true;
  r.stages = 5;          // unused when refitting
  r.tree_levels = 0;     // unused
  r.align_window = 3.5;  // unused: the starts are in the model's geometry
  r.negatives.clear();   // not needed
  r.lip_levels = 2;      // lip trees, which the model had none of, trained on its points
  r.lip_trees = 10;
  r.lip_oversampling = 2;
  TrainSummary rs;
  const vision::AlignModel m = eval::train_alignment(r, rs, quiet);
  fs::remove(file);
  EXPECT_FALSE(stored.has_lips());
  EXPECT_EQ(m.lips.size(), 2u);
  EXPECT_LT(rs.lip_error_after, rs.lip_error_before);
  EXPECT_EQ(m.open_shape, 1);
  EXPECT_EQ(m.open.rows, m.mouth_spec.length() + vision::kOpenShapeFeatures + 1);
  EXPECT_EQ(m.scan_gate.size(), 2u);  // trained again too, without face-free photos here
  EXPECT_GT(rs.gate_crops, 0);
  EXPECT_TRUE(std::isnan(rs.gate_free_pass));
  ASSERT_EQ(m.stages.size(), stored.stages.size());
  for (std::size_t k = 0; k < m.stages.size(); ++k)
    EXPECT_EQ(m.stages[k].w, stored.stages[k].w) << k;
  EXPECT_EQ(m.face.w, stored.face.w);
  EXPECT_EQ(m.face_threshold, stored.face_threshold);
  EXPECT_EQ(m.init_side, stored.init_side);
  EXPECT_EQ(m.window_scale, stored.window_scale);
  for (std::size_t k = 0; k < 68; ++k) {
    EXPECT_EQ(m.mean_shape[k].x, stored.mean_shape[k].x) << k;
    EXPECT_EQ(m.mean_shape[k].y, stored.mean_shape[k].y) << k;
  }
  ASSERT_EQ(m.ert.size(), 2u);
  for (std::size_t l = 0; l < m.ert.size(); ++l) {
    EXPECT_EQ(m.ert[l].leaves, stored.ert[l].leaves) << l;
    EXPECT_EQ(m.ert[l].anchor, stored.ert[l].anchor) << l;
    ASSERT_EQ(m.ert[l].splits.size(), stored.ert[l].splits.size()) << l;
    for (std::size_t k = 0; k < m.ert[l].splits.size(); ++k)
      EXPECT_EQ(m.ert[l].splits[k].thresh, stored.ert[l].splits[k].thresh) << l << " " << k;
  }
  // The open score was trained on well aligned starts (the model's window geometry): about
  // as many as when the model was trained.
  EXPECT_GT(rs.open_samples, sum.open_samples * 9 / 10);
  EXPECT_EQ(rs.face_pos, 0);  // the face score was not trained again
  EXPECT_GE(rs.open_samples, 20);
  EXPECT_GT(rs.open_train_accuracy, 0.5);
  // The opening regressor: on the human-annotated and drawn mouths, its training error well
  // under the spread of the true ratios (about 0.1).
  ASSERT_TRUE(m.has_opening());
  EXPECT_GE(rs.opening_samples, 20);
  // Only the drawn faces: the mouth-open set's points were given by a program, not a person.
  EXPECT_LE(rs.opening_samples, r.synthetic * r.starts);
  EXPECT_LT(rs.opening_train_error, 0.05);
  EXPECT_NO_THROW(m.check());
  EXPECT_EQ(vision::AlignModel::parse(m.serialize()).serialize(), m.serialize());
  // A missing model is an error naming it, before any work.
  r.refit_open = "/nonexistent/model.bin";
  TrainSummary none;
  try {
    (void)eval::train_alignment(r, none, quiet);
    ADD_FAILURE() << "no error for a missing model";
  } catch (const std::exception& e) {
    EXPECT_TRUE(contains(e.what(), "/nonexistent/model.bin")) << e.what();
  }
}

// Refitting the face score too, with spoons drawn on the augmented copies: the stages and the
// 68-point trees stay, the face score is trained again (on faces with a spoon among them), and
// the spoons change what the lip trees learn.
TEST(TrainAlignment, RefitFaceWithSpoonsRetrainsTheFaceScoreAndKeepsTheTrees) {
  TrainOptions o;
  if (const std::string absent = small_tree_run(o); !absent.empty()) GTEST_SKIP() << absent;
  TrainSummary sum;
  const vision::AlignModel base = eval::train_alignment(o, sum, quiet);
  const fs::path file =
      fs::temp_directory_path() / ("mealassist_refit_face_" + std::to_string(::getpid()) + ".bin");
  eval::write_align_model(base, file);
  TrainOptions r = o;
  r.refit_open = file;
  r.refit_gates = false;
  r.lip_levels = 2;
  r.lip_trees = 10;
  r.lip_oversampling = 2;
  r.augment = 1;
  TrainSummary plain_sum, spoon_sum;
  const vision::AlignModel plain = eval::train_alignment(r, plain_sum, quiet);
  r.spoon = 1.0;
  r.refit_face = true;
  const vision::AlignModel m = eval::train_alignment(r, spoon_sum, quiet);
  fs::remove(file);
  EXPECT_EQ(plain_sum.face_pos, 0);  // without refit_face the face score is the model's
  EXPECT_EQ(plain.face.w, base.face.w);
  EXPECT_GT(spoon_sum.face_pos, 20);
  EXPECT_GT(spoon_sum.face_neg, 20);
  EXPECT_NE(m.face.w, base.face.w);
  EXPECT_TRUE(std::isfinite(m.face_threshold));
  EXPECT_GT(spoon_sum.face_pos_pass, 0.9);  // about keep_faces of the aligned faces pass
  ASSERT_EQ(m.stages.size(), base.stages.size());
  for (std::size_t k = 0; k < m.stages.size(); ++k) EXPECT_EQ(m.stages[k].w, base.stages[k].w);
  ASSERT_EQ(m.ert.size(), base.ert.size());
  for (std::size_t l = 0; l < m.ert.size(); ++l) EXPECT_EQ(m.ert[l].leaves, base.ert[l].leaves);
  ASSERT_EQ(m.lips.size(), plain.lips.size());
  bool lips_differ = false;
  for (std::size_t l = 0; l < m.lips.size(); ++l)
    lips_differ = lips_differ || m.lips[l].leaves != plain.lips[l].leaves;
  EXPECT_TRUE(lips_differ);
  EXPECT_NO_THROW(m.check());
}

// A refit puts a model's kept 68-point and lip trees in leaf bases (the defaults: 32 and 16
// components per level) and the model then aligns the drawn face as before.
TEST(TrainAlignment, RefitPutsTheKeptTreesLeavesInABasisAndTheyAlignAlike) {
  TrainOptions o;
  if (const std::string absent = small_tree_run(o); !absent.empty()) GTEST_SKIP() << absent;
  o.lip_levels = 2;
  o.lip_trees = 10;
  o.lip_oversampling = 2;
  o.leaf_components = 0;
  o.lip_leaf_components = 0;
  TrainSummary sum;
  const vision::AlignModel base = eval::train_alignment(o, sum, quiet);
  for (const vision::ErtLevel& lv : base.ert) EXPECT_EQ(lv.components, 0);
  const fs::path file =
      fs::temp_directory_path() / ("mealassist_refit_basis_" + std::to_string(::getpid()) + ".bin");
  eval::write_align_model(base, file);
  TrainOptions r = o;
  r.refit_open = file;
  r.refit_gates = false;
  r.refit_lips = false;
  r.leaf_components = TrainOptions{}.leaf_components;
  r.lip_leaf_components = TrainOptions{}.lip_leaf_components;
  std::vector<std::string> log;
  TrainSummary rs;
  const vision::AlignModel m =
      eval::train_alignment(r, rs, [&](const std::string& line) { log.push_back(line); });
  fs::remove(file);
  ASSERT_EQ(m.ert.size(), base.ert.size());
  for (const vision::ErtLevel& lv : m.ert) {
    EXPECT_EQ(lv.components, 32);
    EXPECT_EQ(lv.leaves.size(), lv.trees() * 4 * 32);  // depth 2: 4 leaves of 32 coefficients
  }
  ASSERT_EQ(m.lips.size(), 2u);
  for (const vision::ErtLevel& lv : m.lips) EXPECT_EQ(lv.components, 16);
  EXPECT_TRUE(std::any_of(log.begin(), log.end(), [](const std::string& l) {
    return contains(l, "refit: trees: leaves in 32 principal directions");
  }));
  const auto f = io::render_synthetic_face(io::SyntheticFaceParams{});
  const vision::RgbView v{f.bgr.data, f.bgr.cols, f.bgr.rows, f.bgr.step[0],
                          vision::ChannelOrder::bgr};
  vision::AlignScratch s1, s2;
  s1.reserve(base);
  s2.reserve(m);
  vision::Shape68 a = vision::place_mean_shape(base, {320, 240, 300}), b = a;
  ASSERT_TRUE(vision::align(v, base, {320, 240, 300}, s1, a));
  ASSERT_TRUE(vision::align(v, m, {320, 240, 300}, s2, b));
  ASSERT_TRUE(vision::lip_fit(v, base, s1, a));
  ASSERT_TRUE(vision::lip_fit(v, m, s2, b));
  double d = 0;
  for (std::size_t k = 0; k < 68; ++k) d += std::hypot(a[k].x - b[k].x, a[k].y - b[k].y) / 68;
  EXPECT_LT(d, 0.5);
  EXPECT_NO_THROW(m.check());
}

// Refitting with the model's lip trees kept and opening trees added: the lip trees are the
// model's, bit for bit, and the opening trees lower the training error the regressor leaves;
// without them the model has none and its opening is the regressor's.
TEST(TrainAlignment, RefitKeepingTheLipTreesAddsOpeningTreesThatLowerTheOpeningsError) {
  TrainOptions o;
  if (const std::string absent = small_tree_run(o); !absent.empty()) GTEST_SKIP() << absent;
  o.lip_levels = 2;
  o.lip_trees = 10;
  o.lip_oversampling = 2;
  TrainSummary sum;
  const vision::AlignModel base = eval::train_alignment(o, sum, quiet);
  ASSERT_TRUE(base.has_lips());
  EXPECT_EQ(base.opening_trees.trees(), 200u);  // by default
  EXPECT_EQ(base.opening_tree_raise, 0.0);      // they only lower the opening
  const fs::path file =
      fs::temp_directory_path() / ("mealassist_refit_lips_" + std::to_string(::getpid()) + ".bin");
  eval::write_align_model(base, file);
  TrainOptions r = o;
  r.refit_open = file;
  r.refit_gates = false;
  r.refit_lips = false;
  r.lip_trees = 20;  // unused: the lip trees are kept
  r.opening_trees.trees = 60;
  r.opening_trees.pool = 100;
  r.opening_trees.min_leaf = 5;
  r.opening_trees.raise = 0.02;
  TrainSummary rs;
  const vision::AlignModel m = eval::train_alignment(r, rs, quiet);
  fs::remove(file);
  ASSERT_EQ(m.lips.size(), base.lips.size());
  for (std::size_t l = 0; l < m.lips.size(); ++l) {
    EXPECT_EQ(m.lips[l].leaves, base.lips[l].leaves) << l;
    EXPECT_EQ(m.lips[l].anchor, base.lips[l].anchor) << l;
  }
  ASSERT_TRUE(m.has_opening_trees());
  EXPECT_EQ(m.opening_trees.trees(), 60u);
  EXPECT_EQ(m.opening_trees.pool(), 100u);
  EXPECT_EQ(m.opening_tree_raise, 0.02);
  // The regressor is the one a refit without trees trains (the trees come after it, with
  // their own random numbers).
  EXPECT_EQ(m.opening.w, base.opening.w);
  EXPECT_GT(rs.opening_train_error, 0.0);
  EXPECT_LT(rs.opening_tree_error, rs.opening_train_error);
  EXPECT_NO_THROW(m.check());
  EXPECT_EQ(vision::AlignModel::parse(m.serialize()).serialize(), m.serialize());
}

}  // namespace
