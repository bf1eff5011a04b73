// End-to-end tests of `mealassist calibrate` and `mealassist measure` (MEALASSIST_BINARY).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "common/run_cli.hpp"
#include "mealassist/io/calib_file.hpp"
#include "mealassist/stereo/calibration.hpp"
#include "temp_dir.hpp"

namespace {

using mealassist::stereo::testing::opencv_pairs_dir;
using mealassist::stereo::testing::TempDir;

using CliRun = mealassist::test::CliResult;

// Fields used: exit_code, all (stdout and stderr).
CliRun run(const std::string& args) { return mealassist::test::run_cli(args); }

bool has(const CliRun& r, const std::string& s) { return r.all.find(s) != std::string::npos; }

TEST(CalibrateCli, MissingOptionsAreUsageErrors) {
  EXPECT_EQ(run("calibrate --left 'a*.jpg' --right 'b*.jpg'").exit_code, 2);
  EXPECT_EQ(run("calibrate -o x.yaml").exit_code, 2);
  const CliRun r = run("calibrate --left a --right b -o x.yaml --board nine");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(has(r, "--board")) << r.all;
  EXPECT_EQ(run("calibrate --help").exit_code, 0);
}

TEST(CalibrateCli, UnwritableOutputIsNamedBeforeCalibrating) {
  TempDir tmp;
  const CliRun r = run("calibrate --left '" + tmp.file("l*.png") + "' --right '" +
                       tmp.file("r*.png") + "' -o " + tmp.file("no/such/dir/c.yaml"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(has(r, "no/such/dir")) << r.all;
  EXPECT_FALSE(has(r, "l*.png")) << "checked the images first: " << r.all;
}

TEST(CalibrateCli, MissingFilesAndUnequalCountsAreNamed) {
  TempDir tmp;
  CliRun r = run("calibrate --left '" + tmp.file("left*.jpg") + "' --right '" +
                 tmp.file("right*.jpg") + "' -o " + tmp.file("c.yaml"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(has(r, "left*.jpg")) << r.all;
  const cv::Mat grey(480, 640, CV_8UC1, cv::Scalar(90));
  for (int i = 0; i < 3; ++i) cv::imwrite(tmp.file("left" + std::to_string(i) + ".png"), grey);
  for (int i = 0; i < 2; ++i) cv::imwrite(tmp.file("right" + std::to_string(i) + ".png"), grey);
  r = run("calibrate --left '" + tmp.file("left*.png") + "' --right '" + tmp.file("right*.png") +
          "' -o " + tmp.file("c.yaml"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(has(r, "matches 3 files")) << r.all;
}

TEST(CalibrateCli, PairsWithoutBoardAreSkippedThenTooFewIsAnError) {
  TempDir tmp;
  const cv::Mat grey(480, 640, CV_8UC1, cv::Scalar(90));
  for (int i = 0; i < 2; ++i) {
    cv::imwrite(tmp.file("left" + std::to_string(i) + ".png"), grey);
    cv::imwrite(tmp.file("right" + std::to_string(i) + ".png"), grey);
  }
  const CliRun r = run("calibrate --left '" + tmp.file("left*.png") + "' --right '" +
                       tmp.file("right*.png") + "' -o " + tmp.file("c.yaml"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(has(r, "skipped left0.png + right0.png: no 9x6 board")) << r.all;
  EXPECT_TRUE(has(r, "at least 5")) << r.all;
  EXPECT_FALSE(std::filesystem::exists(tmp.file("c.yaml")));
}

TEST(StereoCli, CalibrateThenMeasurePairsOnRealImages) {
  const std::string dir = opencv_pairs_dir();
  if (dir.empty()) GTEST_SKIP() << "OpenCV sample stereo pairs not found";
  TempDir tmp;
  const std::string globs =
      "--left '" + dir + "/left[0-9]*.jpg' --right '" + dir + "/right[0-9]*.jpg'";
  CliRun r = run("calibrate " + globs + " --board 9x6 --square 25 -o " + tmp.file("calib.yaml"));
  ASSERT_EQ(r.exit_code, 0) << r.all;
  EXPECT_TRUE(has(r, "calibrated on 13 pairs")) << r.all;
  EXPECT_TRUE(has(r, "RMS reprojection error")) << r.all;
  EXPECT_TRUE(has(r, "RMS epipolar error")) << r.all;
  r = run("measure pairs --calib " + tmp.file("calib.yaml") + " " + globs +
          " --board 9x6 --square 25");
  ASSERT_EQ(r.exit_code, 0) << r.all;
  EXPECT_TRUE(has(r, "model pinhole")) << r.all;
  EXPECT_TRUE(has(r, "model angle")) << r.all;
  EXPECT_TRUE(has(r, "TOTAL")) << r.all;
  // The calibration was made for 640x480: a wrong-size image set is refused by name.
  cv::Mat small = cv::imread(dir + "/left01.jpg");
  cv::Mat half;
  cv::resize(small, half, cv::Size(320, 240));
  cv::imwrite(tmp.file("l1.jpg"), half);
  cv::imwrite(tmp.file("r1.jpg"), half);
  r = run("measure pairs --calib " + tmp.file("calib.yaml") + " --left '" + tmp.file("l*.jpg") +
          "' --right '" + tmp.file("r*.jpg") + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(has(r, "320x240")) << r.all;
}

TEST(MeasureCli, CorruptOrMissingCalibrationIsNamed) {
  TempDir tmp;
  std::ofstream(tmp.file("bad.yaml")) << "%YAML:1.0\n---\nK_left: [1, 2\n : : {\n";
  CliRun r = run("measure grid --calib " + tmp.file("bad.yaml") + " --out " + tmp.file("o"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(has(r, "bad.yaml")) << r.all;
  r = run("measure pairs --calib " + tmp.file("none.yaml") + " --left a --right b");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(has(r, "none.yaml")) << r.all;
  EXPECT_EQ(run("measure").exit_code, 2);
  EXPECT_EQ(run("measure grid --model fisheye").exit_code, 2);
}

TEST(MeasureCli, GridPrintsTheThesisTableAndWritesPlots) {
  TempDir tmp;
  const CliRun r = run("measure grid --out " + tmp.file("out"));
  ASSERT_EQ(r.exit_code, 0) << r.all;
  EXPECT_TRUE(has(r, "model pinhole (calibrated)")) << r.all;
  EXPECT_TRUE(has(r, "model angle (calibrated)")) << r.all;
  EXPECT_TRUE(has(r, "model angle-uncorrected (thesis baseline)")) << r.all;
  EXPECT_TRUE(has(r, "    800  28/28")) << r.all;
  for (const char* f :
       {"grid_xy_pinhole.png", "grid_xy_angle.png", "grid_error_vs_z.png", "grid_points.csv"}) {
    const std::string p = tmp.file("out/") + f;
    ASSERT_TRUE(std::filesystem::exists(p)) << p;
    EXPECT_GT(std::filesystem::file_size(p), 100u) << p;
  }
  EXPECT_FALSE(cv::imread(tmp.file("out/grid_error_vs_z.png")).empty());
}

TEST(CalibrateCli, SameImagesOrSwappedSidesAreRefusedAndNothingIsWritten) {
  const std::string dir = opencv_pairs_dir();
  if (dir.empty()) GTEST_SKIP() << "OpenCV sample stereo pairs not found";
  TempDir tmp;
  CliRun r = run("calibrate --left '" + dir + "/left[0-9]*.jpg' --right '" + dir +
                 "/left[0-9]*.jpg' -o " + tmp.file("same.yaml"));
  EXPECT_EQ(r.exit_code, 1) << r.all;
  EXPECT_TRUE(has(r, "calibration refused")) << r.all;
  EXPECT_TRUE(has(r, "same images")) << r.all;
  EXPECT_FALSE(std::filesystem::exists(tmp.file("same.yaml")));
  r = run("calibrate --left '" + dir + "/right[0-9]*.jpg' --right '" + dir +
          "/left[0-9]*.jpg' -o " + tmp.file("swapped.yaml"));
  EXPECT_EQ(r.exit_code, 1) << r.all;
  EXPECT_TRUE(has(r, "left and right swapped?")) << r.all;
  EXPECT_FALSE(std::filesystem::exists(tmp.file("swapped.yaml")));
}

TEST(MeasureCli, NoiseOutside0To10PxIsAUsageError) {
  for (const char* n : {"1e308", "10.5", "-0.1", "nan"}) {
    const CliRun r = run(std::string("measure grid --noise ") + n);
    EXPECT_EQ(r.exit_code, 2) << n << ": " << r.all;
    EXPECT_TRUE(has(r, "--noise")) << r.all;
  }
}

TEST(MeasureCli, ARigThatCannotSeeTheGridFailsInsteadOfReportingZeroError) {
  TempDir tmp;
  // Both cameras turned 40 deg outward: no common field of view in front of the rig.
  mealassist::stereo::AngleModelParams p = mealassist::stereo::thesis_hardware().angle;
  p.camera1.theta0_deg = 50.0;
  p.camera2.theta0_deg = 130.0;
  const auto rig = mealassist::stereo::calibration_from_angle_model(p, {}, {});
  mealassist::io::write_calibration(tmp.file("out.yaml"), rig);
  const CliRun r = run("measure grid --calib " + tmp.file("out.yaml") + " --out " + tmp.file("o"));
  EXPECT_EQ(r.exit_code, 1) << r.all;
  EXPECT_TRUE(has(r, "out.yaml")) << r.all;
  EXPECT_FALSE(has(r, "0.000 % of Z")) << r.all;
}

TEST(MeasureCli, ADeeplyNestedCalibrationIsRefusedNamingTheFileInsteadOfCrashing) {
  TempDir tmp;
  // 50000 nested flow sequences overflowed the stack of OpenCV's recursive YAML parser.
  std::ofstream(tmp.file("deep.yaml"))
      << "%YAML:1.0\na: " << std::string(50000, '[') << std::string(50000, ']') << "\n";
  std::string xml = "<?xml version=\"1.0\"?>\n<opencv_storage>";
  for (int i = 0; i < 50000; ++i) xml += "<a>";
  std::ofstream(tmp.file("deep.xml")) << xml;
  for (const char* name : {"deep.yaml", "deep.xml"}) {
    const CliRun r = run("measure grid --calib " + tmp.file(name) + " --out " + tmp.file("o"));
    ASSERT_TRUE(r.exited()) << r.describe();
    EXPECT_EQ(r.exit_code, 1) << r.all;
    EXPECT_TRUE(has(r, tmp.file(name))) << r.all;
    EXPECT_TRUE(has(r, "nests deeper than 64 levels")) << r.all;
  }
}

TEST(MeasureCli, AnEmptyCalibrationSaysSoInWords) {
  TempDir tmp;
  std::ofstream(tmp.file("empty.yaml")).close();
  const CliRun r =
      run("measure grid --calib " + tmp.file("empty.yaml") + " --out " + tmp.file("o"));
  EXPECT_EQ(r.exit_code, 1) << r.all;
  EXPECT_TRUE(has(r, "'" + tmp.file("empty.yaml") + "' is empty")) << r.all;
  EXPECT_FALSE(has(r, "Assertion")) << r.all;
}

TEST(StereoCli, AFifoGivenAsAnImageOrCalibrationIsRefusedInsteadOfHanging) {
  TempDir tmp;
  ASSERT_EQ(::mkfifo(tmp.file("left1.png").c_str(), 0600), 0);
  ASSERT_EQ(::mkfifo(tmp.file("calib.yaml").c_str(), 0600), 0);
  const cv::Mat grey(480, 640, CV_8UC1, cv::Scalar(90));
  ASSERT_TRUE(cv::imwrite(tmp.file("right1.png"), grey));
  const std::string globs =
      "--left " + tmp.file("left1.png") + " --right " + tmp.file("right1.png");
  mealassist::io::write_calibration(tmp.file("good.yaml"), mealassist::stereo::thesis_hardware());
  for (const std::string& args :
       {"calibrate " + globs + " -o " + tmp.file("c.yaml"),
        "measure pairs --calib " + tmp.file("good.yaml") + " " + globs,
        "measure pairs --calib " + tmp.file("calib.yaml") + " " + globs}) {
    const CliRun r = mealassist::test::run_cli(args, std::chrono::seconds(20));
    ASSERT_TRUE(r.exited()) << r.describe();
    EXPECT_EQ(r.exit_code, 1) << r.all;
    EXPECT_TRUE(has(r, "not a regular file")) << r.all;
  }
}

TEST(CalibrateCli, ASquareOutside1To500MmIsAUsageErrorInWords) {
  for (const char* sq : {"1e10", "1e308", "1e-300", "0.5", "501", "-25", "nan", "25mm"}) {
    for (const std::string cmd : {"calibrate --left a --right b -o x.yaml",
                                  "measure pairs --calib c.yaml --left a --right b"}) {
      const CliRun r = run(cmd + " --square " + sq);
      EXPECT_EQ(r.exit_code, 2) << sq << ": " << r.all;
      EXPECT_TRUE(has(r, "--square is the side of one chessboard square in mm, from 1 to 500"))
          << r.all;
      EXPECT_FALSE(has(r, "Assertion")) << r.all;
    }
  }
}

TEST(MeasureCli, PairsExitsOneWhenAModelMeasuredNoSpacing) {
  const std::string dir = opencv_pairs_dir();
  if (dir.empty()) GTEST_SKIP() << "OpenCV sample stereo pairs not found";
  TempDir tmp;
  const std::string globs =
      "--left '" + dir + "/left[0-9]*.jpg' --right '" + dir + "/right[0-9]*.jpg'";
  ASSERT_EQ(run("calibrate " + globs + " -o " + tmp.file("calib.yaml")).exit_code, 0);
  // fx = 1e300: the angle model's triangulation fails at every corner.
  std::ifstream in(tmp.file("calib.yaml"));
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto at = text.find("data: [ ", text.find("K_left")) + 8;
  text.replace(at, text.find(',', at) - at, "1e300");
  std::ofstream(tmp.file("huge.yaml")) << text;
  const CliRun r = run("measure pairs --calib " + tmp.file("huge.yaml") + " " + globs);
  EXPECT_EQ(r.exit_code, 1) << r.all;
  EXPECT_TRUE(has(r, "measured no corner spacing")) << r.all;
  EXPECT_TRUE(has(r, "huge.yaml")) << r.all;
}

}  // namespace
