// The mealassist command's top level and the options every user meets first: --version, the
// help of each subcommand (-h, --help, `help COMMAND`), the refused options, the calibration's
// messages about globs and board sizes, and detect's JSON record.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "common/run_cli.hpp"
#include "stereo/temp_dir.hpp"

namespace {

using mealassist::stereo::testing::opencv_pairs_dir;
using mealassist::stereo::testing::TempDir;
using mealassist::test::CliResult;
using mealassist::test::run_cli;
using mealassist::test::shell_quote;

const std::vector<std::string> kCommands = {"run",       "detect",  "evaluate", "train",
                                            "calibrate", "measure", "servo"};

bool has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(Version, PrintsTheProjectVersionAndExitsZero) {
  const CliResult r = run_cli("--version");
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_EQ(r.exit_code, 0) << r.describe();
  EXPECT_EQ(r.out.rfind(std::string("mealassist ") + MEALASSIST_PROJECT_VERSION, 0), 0u)
      << r.describe();
  EXPECT_EQ(r.out.back(), '\n');
  EXPECT_TRUE(r.err.empty()) << r.err;
}

TEST(Help, EveryCommandGivesItsOwnHelpForDashHDashDashHelpAndHelpCommand) {
  for (const std::string& c : kCommands) {
    const CliResult dash_h = run_cli(c + " -h");
    const CliResult dash_dash = run_cli(c + " --help");
    const CliResult help_c = run_cli("help " + c);
    for (const CliResult* r : {&dash_h, &dash_dash, &help_c}) {
      ASSERT_TRUE(r->exited()) << r->describe();
      EXPECT_EQ(r->exit_code, 0) << r->describe();
      EXPECT_EQ(r->out.rfind("usage: mealassist " + c, 0), 0u) << r->describe();
    }
    EXPECT_EQ(dash_h.out, dash_dash.out) << c;
    EXPECT_EQ(help_c.out, dash_dash.out) << c;
  }
}

TEST(Help, DashHAmongOtherArgumentsIsHelpNotAFileName) {
  TempDir tmp;
  // Before, `detect -h` looked for an image called "-h" (exit 1: cannot read '-h').
  for (const char* args : {"detect -h", "detect photo.jpg -h --json", "calibrate -h",
                           "measure grid -h", "servo --port sim -h ping"}) {
    const CliResult r = run_cli(args);
    EXPECT_EQ(r.exit_code, 0) << r.describe();
    EXPECT_TRUE(has(r.out, "usage: mealassist")) << r.describe();
    EXPECT_FALSE(has(r.all, "cannot read")) << r.describe();
  }
}

TEST(Help, ListsEverySubcommandAndEveryServoAction) {
  const CliResult r = run_cli("help");
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  for (const std::string& c : kCommands) EXPECT_TRUE(has(r.out, "\n  " + c + " ")) << c;
  // The actions as `mealassist servo` itself knows them (its unknown-action message).
  const CliResult bad = run_cli("servo --port sim dance");
  ASSERT_EQ(bad.exit_code, 2) << bad.describe();
  const auto open = bad.err.find("unknown action 'dance' (");
  ASSERT_NE(open, std::string::npos) << bad.err;
  const auto from = open + std::string("unknown action 'dance' (").size();
  std::stringstream actions(bad.err.substr(from, bad.err.find(')', from) - from));
  int count = 0;
  for (std::string a; std::getline(actions, a, ',');) {
    a.erase(0, a.find_first_not_of(' '));
    EXPECT_TRUE(has(r.out, a)) << "servo action " << a << " missing from help:\n" << r.out;
    ++count;
  }
  EXPECT_EQ(count, 8);  // ping, move, home, free, hold, read, id, set-id
}

TEST(Help, OfAnUnknownCommandIsAUsageError) {
  const CliResult r = run_cli("help frobnicate");
  EXPECT_EQ(r.exit_code, 2) << r.describe();
  EXPECT_TRUE(has(r.err, "unknown command 'frobnicate'")) << r.describe();
}

TEST(Limit, ZeroIsRefusedNamingTheWayToTakeEveryFace) {
  TempDir tmp;
  const std::string dir = shell_quote(tmp.path());
  for (const std::string& args : {"evaluate --dataset " + dir + " --limit 0 --report " + dir,
                                  "train --dataset " + dir + " --negatives " + dir + " --out " +
                                      tmp.file("m.bin") + " --limit 0"}) {
    const CliResult r = run_cli(args);
    EXPECT_EQ(r.exit_code, 2) << r.describe();
    EXPECT_TRUE(has(r.err, "--limit must be at least 1, got 0")) << r.describe();
    EXPECT_TRUE(has(r.err, "leave --limit out to take every face")) << r.describe();
  }
}

TEST(Set, AnAlignmentFieldIsRefusedWithTheThesisPresetThatNeverReadsIt) {
  TempDir tmp;
  const std::string out = " --out " + shell_quote(tmp.path());
  const CliResult thesis =
      run_cli("detect --sample --preset thesis --set align_face_margin=-0.1" + out);
  EXPECT_EQ(thesis.exit_code, 2) << thesis.describe();
  EXPECT_TRUE(has(thesis.err, "'align_face_margin' is a field of the learned face alignment"))
      << thesis.describe();
  EXPECT_TRUE(has(thesis.err, "preset thesis does not run")) << thesis.describe();
  // The default preset runs the alignment: the same setting is taken.
  const CliResult dflt = run_cli("detect --sample --set align_face_margin=-0.1" + out);
  EXPECT_EQ(dflt.exit_code, 0) << dflt.describe();
  // A field both presets use is taken by the thesis preset.
  const CliResult shared = run_cli("detect --sample --preset thesis --set skin.r_max=170" + out);
  EXPECT_EQ(shared.exit_code, 0) << shared.describe();
  // evaluate names the preset the same way.
  const CliResult eval = run_cli("evaluate --dataset " + shell_quote(tmp.path()) +
                                 " --preset thesis --set align_open_margin=0.2 --report " +
                                 shell_quote(tmp.file("r")));
  EXPECT_EQ(eval.exit_code, 2) << eval.describe();
  EXPECT_TRUE(has(eval.err, "align_open_margin")) << eval.describe();
}

nlohmann::json detect_record(const std::string& args, const TempDir& tmp) {
  const CliResult r = run_cli("detect --sample --json --out " + shell_quote(tmp.path()) + args);
  EXPECT_EQ(r.exit_code, 0) << r.describe();
  return nlohmann::json::parse(r.out.substr(0, r.out.find('\n')));
}

TEST(DetectJson, TheDefaultPresetLeavesOutTheFieldsOfStepsItDoesNotRun) {
  TempDir tmp;
  const auto rec = detect_record("", tmp);
  ASSERT_TRUE(rec.at("face").at("found").get<bool>()) << rec.dump(2);
  ASSERT_TRUE(rec.at("nostrils").at("found").get<bool>()) << rec.dump(2);
  EXPECT_FALSE(rec["face"].contains("skin_px")) << rec.dump(2);
  EXPECT_FALSE(rec["nostrils"].contains("dark_threshold")) << rec.dump(2);
  EXPECT_FALSE(rec["nostrils"].contains("pair")) << rec.dump(2);
  EXPECT_FALSE(rec["nostrils"].contains("candidates")) << rec.dump(2);
  EXPECT_TRUE(rec["nostrils"].contains("left")) << rec.dump(2);
  EXPECT_TRUE(rec.contains("alignment")) << rec.dump(2);
}

TEST(DetectJson, TheThesisPresetKeepsItsThresholdAndPair) {
  TempDir tmp;
  const auto rec = detect_record(" --preset thesis", tmp);
  ASSERT_TRUE(rec.at("nostrils").at("found").get<bool>()) << rec.dump(2);
  EXPECT_GT(rec["face"].at("skin_px").get<int>(), 0) << rec.dump(2);
  EXPECT_GT(rec["nostrils"].at("dark_threshold").get<int>(), 0) << rec.dump(2);
  const auto pair = rec["nostrils"].at("pair");
  ASSERT_EQ(pair.size(), 2u);
  EXPECT_GE(pair[0].get<int>(), 0);
  EXPECT_GE(pair[1].get<int>(), 0);
  EXPECT_FALSE(rec["nostrils"].at("candidates").empty()) << rec.dump(2);
}

TEST(DetectJson, EveryRecordCarriesTheVersionAndTheDetectionTime) {
  TempDir tmp;
  const CliResult v = run_cli("--version");
  for (const std::string preset : {"default", "thesis"}) {
    const auto rec = detect_record(" --preset " + preset, tmp);
    EXPECT_EQ("mealassist " + rec.at("version").get<std::string>() + "\n", v.out) << preset;
    EXPECT_GE(rec.at("detect_ms").get<double>(), 0.0);
    EXPECT_LT(rec.at("detect_ms").get<double>(), 60000.0);
    const std::string at = rec.at("detected_at").get<std::string>();
    EXPECT_EQ(at.size(), 24u) << at;  // 2026-12-17T14:56:21.042Z
    EXPECT_EQ(at.back(), 'Z') << at;
    EXPECT_EQ(at[10], 'T') << at;
  }
}

TEST(DetectImage, TheDefaultPresetDrawsThe68PointsAndAWidePhotoIsWrittenAt1280Px) {
  TempDir tmp;
  const auto rec = detect_record("", tmp);
  ASSERT_TRUE(rec.contains("alignment")) << rec.dump(2);
  EXPECT_DOUBLE_EQ(rec.at("annotated_scale").get<double>(), 1.0) << rec.dump(2);
  const cv::Mat img = cv::imread(rec.at("annotated").get<std::string>());
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, rec.at("width").get<int>());
  // The points are small magenta dots (a few may lie under another drawing).
  int dots = 0;
  for (const auto& p : rec["alignment"].at("points68")) {
    const int x = static_cast<int>(std::lround(p[0].get<double>()));
    const int y = static_cast<int>(std::lround(p[1].get<double>()));
    if (x < 0 || y < 0 || x >= img.cols || y >= img.rows) continue;
    dots += img.at<cv::Vec3b>(y, x) == cv::Vec3b(255, 0, 255) ? 1 : 0;
  }
  EXPECT_GE(dots, 60);
  // The thesis preset draws no points.
  const auto thesis = detect_record(" --preset thesis", tmp);
  EXPECT_FALSE(thesis.contains("alignment"));

  // A photo wider than 1280 px: the annotation is written 1280 px wide and the record says so.
  const cv::Mat sample = cv::imread(tmp.file("sample.png"));
  ASSERT_FALSE(sample.empty());
  cv::Mat big;
  cv::resize(sample, big, cv::Size(sample.cols * 4, sample.rows * 4), 0, 0, cv::INTER_CUBIC);
  cv::imwrite(tmp.file("wide.png"), big);
  const CliResult r = run_cli("detect --json --out " + shell_quote(tmp.path()) + " " +
                              shell_quote(tmp.file("wide.png")));
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  const auto wide = nlohmann::json::parse(r.out.substr(0, r.out.find('\n')));
  EXPECT_EQ(wide.at("width").get<int>(), big.cols);
  EXPECT_NEAR(wide.at("annotated_scale").get<double>(), 1280.0 / big.cols, 1e-6) << wide.dump(2);
  const cv::Mat small = cv::imread(wide.at("annotated").get<std::string>());
  ASSERT_FALSE(small.empty());
  EXPECT_EQ(small.cols, 1280);
  EXPECT_NEAR(small.rows, big.rows * 1280.0 / big.cols, 1.0);
}

TEST(DetectImage, TheHelpSaysWhatTheAnnotationShows) {
  const CliResult r = run_cli("detect --help");
  EXPECT_TRUE(has(r.out, "68 points")) << r.out;
  EXPECT_TRUE(has(r.out, "1280 px")) << r.out;
  EXPECT_TRUE(has(r.out, "annotated_scale")) << r.out;
}

// ---- calibrate: the glob that also matches another file, a board size that does not fit ----

/// Grey images: left/right01..03 at 64x48 and one more left/right.png of another size, as the
/// OpenCV sample folder has left.jpg beside left01.jpg.
void write_glob_folder(const TempDir& tmp, bool odd_right) {
  const cv::Mat grey(48, 64, CV_8UC1, cv::Scalar(128)), odd(40, 60, CV_8UC1, cv::Scalar(128));
  for (const char* n : {"01", "02", "03"}) {
    cv::imwrite(tmp.file(std::string("left") + n + ".png"), grey);
    cv::imwrite(tmp.file(std::string("right") + n + ".png"), grey);
  }
  cv::imwrite(tmp.file("left.png"), odd);
  if (odd_right) cv::imwrite(tmp.file("right.png"), odd);
}

TEST(CalibrateGlob, AnImageOfAnotherSizeIsNamedWithTheNarrowerGlob) {
  TempDir tmp;
  write_glob_folder(tmp, /*odd_right=*/true);
  const CliResult r =
      run_cli("calibrate --left " + shell_quote(tmp.file("left*.png")) + " --right " +
              shell_quote(tmp.file("right*.png")) + " -o " + shell_quote(tmp.file("calib.yaml")));
  EXPECT_EQ(r.exit_code, 1) << r.describe();
  // left.png sorts first, but it is the odd one: it is named, not left01.png.
  EXPECT_TRUE(has(r.err, "image '" + tmp.file("left.png") +
                             "' is 60x40 but 6 of the 8 images "
                             "are 64x48"))
      << r.describe();
  EXPECT_TRUE(has(r.err, "--left '" + tmp.file("left[0-9]*.png") + "' leaves it out"))
      << r.describe();
  EXPECT_FALSE(std::filesystem::exists(tmp.file("calib.yaml")));
}

TEST(CalibrateGlob, UnequalCountsNameTheFileThatDoesNotFit) {
  TempDir tmp;
  write_glob_folder(tmp, /*odd_right=*/false);
  const CliResult r =
      run_cli("calibrate --left " + shell_quote(tmp.file("left*.png")) + " --right " +
              shell_quote(tmp.file("right*.png")) + " -o " + shell_quote(tmp.file("calib.yaml")));
  EXPECT_EQ(r.exit_code, 1) << r.describe();
  EXPECT_TRUE(has(r.err, "matches 4 files")) << r.describe();
  EXPECT_TRUE(has(r.err,
                  "also matches 'left.png', whose name does not fit the others' "
                  "(left01.png, ...)"))
      << r.describe();
  EXPECT_TRUE(has(r.err, "--left '" + tmp.file("left[0-9]*.png") + "'")) << r.describe();
}

TEST(CalibrateBoard, ABoardSizeThatDoesNotFitIsWarnedAbout) {
  const std::string dir = opencv_pairs_dir();
  if (dir.empty()) GTEST_SKIP() << "OpenCV stereo sample pairs not installed (opencv-doc)";
  TempDir tmp;
  const CliResult r = run_cli("calibrate --left " + shell_quote(dir + "/left[0-9]*.jpg") +
                              " --right " + shell_quote(dir + "/right[0-9]*.jpg") +
                              " --board 8x6 -o " + shell_quote(tmp.file("calib.yaml")));
  ASSERT_TRUE(r.exited()) << r.describe();
  EXPECT_TRUE(has(r.err, "is --board 8x6 right? It counts INNER corners")) << r.describe();
  // The right size calibrates without a warning.
  const CliResult good = run_cli("calibrate --left " + shell_quote(dir + "/left[0-9]*.jpg") +
                                 " --right " + shell_quote(dir + "/right[0-9]*.jpg") +
                                 " --board 9x6 -o " + shell_quote(tmp.file("good.yaml")));
  EXPECT_EQ(good.exit_code, 0) << good.describe();
  EXPECT_FALSE(has(good.err, "warning")) << good.describe();
}

}  // namespace
