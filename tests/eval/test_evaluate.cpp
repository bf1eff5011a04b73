// The evaluation run on hand-made folders with a scripted method: grayscale photos counted and
// left out, undecodable images reported, collections split, the crop handed to the method,
// and the accuracy targets checked from the scores.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <new>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "mealassist/eval/evaluate.hpp"
#include "mealassist/eval/report.hpp"

namespace fs = std::filesystem;
using namespace mealassist::eval;

namespace {

// Reports a face box at a fixed place and remembers the frame sizes it saw.
class ScriptedMethod final : public Method {
 public:
  explicit ScriptedMethod(std::optional<cv::Rect2f> face) : face_(face) {}
  std::string name() const override { return "scripted"; }
  bool has_nostrils() const override { return true; }
  bool has_open() const override { return true; }
  MethodOutput run(const cv::Mat& bgr, cv::Point2f) override {
    sizes.push_back(bgr.size());
    MethodOutput o;
    if (face_) {
      o.face = *face_;
      o.faces.push_back(*face_);
    }
    o.open = false;
    return o;
  }
  std::vector<cv::Size> sizes;

 private:
  std::optional<cv::Rect2f> face_;
};

std::string pts_square(float x0, float y0, float size) {
  // 68 points spread over a square face box (only the box and IOD matter here).
  std::ostringstream s;
  for (int i = 0; i < 68; ++i)
    s << (x0 + 1 + size * static_cast<float>(i % 9) / 8.f) << ' '
      << (y0 + 1 + size * static_cast<float>(i / 9) / 7.f) << '\n';
  return s.str();
}

struct Folder {
  fs::path root;
  explicit Folder(const std::string& name) {
    root = fs::temp_directory_path() / ("mealassist_evalrun_" + name);
    fs::remove_all(root);
    fs::create_directories(root);
  }
  ~Folder() { fs::remove_all(root); }
  void face(const std::string& stem, const cv::Mat& img) const {
    ASSERT_TRUE(cv::imwrite((root / (stem + ".png")).string(), img));
    std::ofstream(root / (stem + ".pts")) << pts_square(100, 80, 120);
  }
};

cv::Mat colour() { return cv::Mat(400, 400, CV_8UC3, cv::Scalar(70, 110, 170)); }

}  // namespace

TEST(RunEvaluation, CountsGrayscalePhotosAndReportsUndecodableOnes) {
  Folder f("gray");
  f.face("a", colour());
  f.face("b", cv::Mat(400, 400, CV_8UC1, cv::Scalar(128)));
  f.face("c", colour());
  std::ofstream(f.root / "c.png") << "not a png";  // broken image, valid pts
  std::vector<std::unique_ptr<Method>> methods;
  methods.push_back(std::make_unique<ScriptedMethod>(std::nullopt));
  auto* m = static_cast<ScriptedMethod*>(methods[0].get());
  const EvalRun run = run_evaluation({f.root}, EvalOptions{}, methods, {true}, nullptr);
  ASSERT_EQ(run.folders.size(), 1u);
  const FolderRun& fr = run.folders[0];
  EXPECT_EQ(fr.considered, 3);
  EXPECT_EQ(fr.faces.size(), 1u);
  EXPECT_EQ(fr.grayscale_faces, 1);
  EXPECT_EQ(fr.grayscale_images, 1);
  ASSERT_EQ(fr.unreadable.size(), 1u);
  EXPECT_EQ(fr.unreadable[0].file, "c.png");
  ASSERT_EQ(m->sizes.size(), 1u);
  EXPECT_EQ(m->sizes[0], cv::Size(640, 480));
  // The truth box, moved into the crop, is a third of its width.
  EXPECT_NEAR(fr.faces[0].truth.face_box.width / 640.0, 1.0 / 3.0, 0.02);
}

// Broken annotation does not end the run: a box far larger than its photo (its crop would not
// fit in memory), a box beside the photo and points whose eye corners coincide are left out by
// name; an undecodable photo shared by two faces gives both the reason.
TEST(RunEvaluation, LeavesOutFacesWithBrokenAnnotationByName) {
  Folder f("badfaces");
  f.face("good", colour());
  ASSERT_TRUE(cv::imwrite((f.root / "huge.png").string(), colour()));
  // Centred on the photo, 300 times its size.
  std::ofstream(f.root / "huge.pts") << pts_square(-59800, -59800, 120000);
  ASSERT_TRUE(cv::imwrite((f.root / "beside.png").string(), colour()));
  std::ofstream(f.root / "beside.pts") << pts_square(900, 80, 120);
  ASSERT_TRUE(cv::imwrite((f.root / "eyes.png").string(), colour()));
  {
    // Point 45 (0-based) written where point 36 is.
    std::istringstream in(pts_square(100, 80, 120));
    std::vector<std::string> lines;
    for (std::string line; std::getline(in, line);) lines.push_back(line);
    ASSERT_EQ(lines.size(), 68u);
    lines[45] = lines[36];
    std::ofstream out(f.root / "eyes.pts");
    for (const auto& l : lines) out << l << '\n';
  }
  std::ofstream(f.root / "pair.xml")
      << "<dataset><images><image file='broken.jpg'><box top='10' left='20' width='30' "
         "height='40'/>"
         "<box top='60' left='20' width='30' height='40'/></image></images></dataset>";
  std::ofstream(f.root / "broken.jpg") << "not a jpeg";
  std::vector<std::unique_ptr<Method>> methods;
  methods.push_back(std::make_unique<ScriptedMethod>(std::nullopt));
  const EvalRun run = run_evaluation({f.root}, EvalOptions{}, methods, {true}, nullptr);
  ASSERT_EQ(run.folders.size(), 1u);
  const FolderRun& fr = run.folders[0];
  ASSERT_EQ(fr.faces.size(), 1u);
  EXPECT_EQ(fr.faces[0].id.find("good"), 0u) << fr.faces[0].id;
  std::map<std::string, std::string> why;
  for (const auto& b : fr.bad_faces) why[b.file] = b.reason;
  ASSERT_EQ(why.size(), 3u);
  for (const auto& [id, reason] : why) {
    if (id.find("huge") != std::string::npos || id.find("beside") != std::string::npos)
      EXPECT_NE(reason.find("does not fit the 400 x 400 photo"), std::string::npos)
          << id << ": " << reason;
    else
      EXPECT_NE(reason.find("inter-ocular distance"), std::string::npos) << id << ": " << reason;
  }
  ASSERT_EQ(fr.unreadable.size(), 2u);
  for (const auto& u : fr.unreadable)
    EXPECT_EQ(u.reason, "unreadable or not an image format OpenCV decodes") << u.file;
}

// The photos go through detect's checked loader: a truncated JPEG (which plain cv::imread
// decoded, its lower half grey, and scored as a face) and a FIFO (which hung the run) are
// named as unreadable.
TEST(RunEvaluation, TruncatedJpegsAndFifosAreUnreadableNotScored) {
  Folder f("checked");
  f.face("good", colour());
  cv::Mat photo(400, 400, CV_8UC3);
  cv::randu(photo, 0, 255);
  std::vector<std::uint8_t> jpg;
  ASSERT_TRUE(cv::imencode(".jpg", photo, jpg));
  std::ofstream(f.root / "cut.jpg", std::ios::binary)
      .write(reinterpret_cast<const char*>(jpg.data()),
             static_cast<std::streamsize>(jpg.size() * 2 / 3));
  std::ofstream(f.root / "cut.pts") << pts_square(100, 80, 120);
  ASSERT_EQ(::mkfifo((f.root / "fifo.png").c_str(), 0600), 0);
  std::ofstream(f.root / "fifo.pts") << pts_square(100, 80, 120);
  std::vector<std::unique_ptr<Method>> methods;
  methods.push_back(std::make_unique<ScriptedMethod>(std::nullopt));
  const EvalRun run = run_evaluation({f.root}, EvalOptions{}, methods, {true}, nullptr);
  const FolderRun& fr = run.folders.at(0);
  ASSERT_EQ(fr.faces.size(), 1u);
  EXPECT_EQ(fr.faces[0].id, "good");
  std::map<std::string, std::string> why;
  for (const auto& u : fr.unreadable) why[u.file] = u.reason;
  EXPECT_NE(why["cut.jpg"].find("truncated JPEG"), std::string::npos) << why["cut.jpg"];
  EXPECT_NE(why["fifo.png"].find("not a regular file"), std::string::npos) << why["fifo.png"];
}

// Runs out of memory on the first face it is given.
class OutOfMemoryOnce final : public Method {
 public:
  std::string name() const override { return "oom"; }
  bool has_nostrils() const override { return false; }
  bool has_open() const override { return false; }
  MethodOutput run(const cv::Mat&, cv::Point2f) override {
    if (calls_++ == 0) throw std::bad_alloc();
    return {};
  }

 private:
  int calls_ = 0;
};

TEST(RunEvaluation, AFaceThatRunsOutOfMemoryIsLeftOutByNameAndTheRunGoesOn) {
  Folder f("oom");
  f.face("a", colour());
  f.face("b", colour());
  std::vector<std::unique_ptr<Method>> methods;
  methods.push_back(std::make_unique<OutOfMemoryOnce>());
  const EvalRun run = run_evaluation({f.root}, EvalOptions{}, methods, {false}, nullptr);
  const FolderRun& fr = run.folders.at(0);
  ASSERT_EQ(fr.faces.size(), 1u);
  EXPECT_EQ(fr.faces[0].id, "b");
  ASSERT_EQ(fr.bad_faces.size(), 1u);
  EXPECT_EQ(fr.bad_faces[0].file, "a");
  EXPECT_NE(fr.bad_faces[0].reason.find("not enough memory"), std::string::npos)
      << fr.bad_faces[0].reason;
  EXPECT_NE(fr.bad_faces[0].reason.find("a.png"), std::string::npos) << fr.bad_faces[0].reason;
}

TEST(RunEvaluation, SplitsACollectionIntoItsAnnotatedFolders) {
  Folder top("collection");
  for (const char* sub : {"one", "two"}) {
    fs::create_directories(top.root / sub);
    ASSERT_TRUE(cv::imwrite((top.root / sub / "a.png").string(), colour()));
    std::ofstream(top.root / sub / "a.pts") << pts_square(100, 80, 120);
  }
  const auto dirs = expand_dataset_dirs({top.root});
  ASSERT_EQ(dirs.size(), 2u);
  EXPECT_EQ(dirs[0].filename(), "one");
  EXPECT_EQ(expand_dataset_dirs({top.root / "one"}).size(), 1u);
}

TEST(CheckTargets, MetOnlyWhenTheMeasuredShareReachesTheGoal) {
  Folder f("afw_300w");
  for (const char* stem : {"f0", "f1", "f2", "f3"}) f.face(stem, colour());
  // Scores set by hand after the run: every face found, one nostril error of 0.05 IOD.
  std::vector<std::unique_ptr<Method>> methods;
  methods.push_back(std::make_unique<ScriptedMethod>(std::nullopt));
  EvalRun run = run_evaluation({f.root}, EvalOptions{}, methods, {true}, nullptr);
  ASSERT_EQ(run.folders[0].faces.size(), 4u);
  for (auto& r : run.folders[0].faces) r.scores[0].found = true;
  run.folders[0].faces[0].scores[0].nostril_err_iod = 0.05;
  const auto checks = check_targets(run, 0);
  std::map<std::string, bool> met;
  std::map<std::string, double> value;
  for (const auto& c : checks) {
    met[c.target] = c.met;
    value[c.target] = c.value;
  }
  EXPECT_TRUE(met.at("face found >= 95 %"));
  EXPECT_DOUBLE_EQ(value.at("nostril midpoint <= 0.10 IOD on >= 90 %"), 0.25);
  EXPECT_FALSE(met.at("nostril midpoint <= 0.10 IOD on >= 90 %"));
  EXPECT_EQ(checks.front().folder, "mealassist_evalrun_afw_300w");
}
