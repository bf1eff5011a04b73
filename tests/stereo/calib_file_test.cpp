#include "mealassist/io/calib_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <regex>
#include <sstream>

#include "mealassist/common/error.hpp"
#include "temp_dir.hpp"
#include "test_rigs.hpp"

namespace mealassist::io {
namespace {

using stereo::StereoCalibration;

std::string slurp(const std::string& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
void dump(const std::string& p, const std::string& text) { std::ofstream(p) << text; }

std::string config_error(const std::string& path) {
  try {
    read_calibration(path);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no ConfigError)";
}

TEST(CalibrationFile, WriteThenReadGivesTheSameCalibration) {
  stereo::testing::TempDir dir;
  StereoCalibration c = stereo::testing::tilted_rig();
  c.rms_reprojection_px = 0.4321;
  c.rms_epipolar_px = 0.1234;
  c.opencv_sample_epipolar_px = 0.2468;
  c.pairs_used = 13;
  write_calibration(dir.file("c.yaml"), c);
  const StereoCalibration r = read_calibration(dir.file("c.yaml"));
  EXPECT_EQ(r.left.width_px, 640);
  EXPECT_EQ(r.right.height_px, 480);
  EXPECT_DOUBLE_EQ(r.left.fx_px, c.left.fx_px);
  EXPECT_DOUBLE_EQ(r.right.cy_px, c.right.cy_px);
  EXPECT_DOUBLE_EQ(r.left.distortion.k3, c.left.distortion.k3);
  EXPECT_DOUBLE_EQ(r.right.distortion.p2, c.right.distortion.p2);
  for (size_t i = 0; i < 9; ++i) EXPECT_DOUBLE_EQ(r.R[i], c.R[i]);
  for (size_t i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(r.T_mm[i], c.T_mm[i]);
  EXPECT_DOUBLE_EQ(r.rms_reprojection_px, 0.4321);
  EXPECT_DOUBLE_EQ(r.rms_epipolar_px, 0.1234);
  EXPECT_DOUBLE_EQ(r.opencv_sample_epipolar_px, 0.2468);
  EXPECT_EQ(r.pairs_used, 13);
  EXPECT_DOUBLE_EQ(r.angle.baseline_mm, c.angle.baseline_mm);
  EXPECT_DOUBLE_EQ(r.angle.camera1.roll_deg, c.angle.camera1.roll_deg);
  EXPECT_DOUBLE_EQ(r.angle.camera2.theta0_deg, c.angle.camera2.theta0_deg);
  EXPECT_DOUBLE_EQ(r.angle.camera2.centre_y_px, c.angle.camera2.centre_y_px);
  EXPECT_NE(slurp(dir.file("c.yaml")).find("K_left: !!opencv-matrix"), std::string::npos);
}

TEST(CalibrationFile, MissingFileIsAConfigErrorNamingIt) {
  const std::string msg = config_error("/nonexistent/calib.yaml");
  EXPECT_NE(msg.find("/nonexistent/calib.yaml"), std::string::npos) << msg;
}

TEST(CalibrationFile, CorruptYamlIsAConfigErrorNamingTheFile) {
  stereo::testing::TempDir dir;
  dump(dir.file("bad.yaml"), "%YAML:1.0\n---\nK_left: [1, 2\n  : : {\n");
  const std::string msg = config_error(dir.file("bad.yaml"));
  EXPECT_NE(msg.find("bad.yaml"), std::string::npos) << msg;
  dump(dir.file("text.yaml"), "this is not a calibration\n");
  EXPECT_NE(config_error(dir.file("text.yaml")).find("text.yaml"), std::string::npos);
}

TEST(CalibrationFile, YamlThatMakesOpenCvsParserThrowALengthErrorIsAConfigError) {
  // Found by fuzz/fuzz_calibration: OpenCV's YAML parser throws std::length_error (not a
  // cv::Exception) on this 16-byte file.
  stereo::testing::TempDir dir;
  dump(dir.file("short.yaml"), "%YAML:1.\n s:3\n :");
  const std::string msg = config_error(dir.file("short.yaml"));
  EXPECT_NE(msg.find("short.yaml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not valid YAML"), std::string::npos) << msg;
  EXPECT_FALSE(is_opencv_stereo_intrinsics(dir.file("short.yaml")));
}

TEST(CalibrationFile, AMatrixDeclaringAHugeSizeIsRefusedBeforeItIsAllocated) {
  // Found by fuzz/fuzz_calibration: `rows: 1000000000` made OpenCV allocate 24 GB for K_left.
  stereo::testing::TempDir dir;
  write_calibration(dir.file("c.yaml"), stereo::testing::tilted_rig());
  std::string text = slurp(dir.file("c.yaml"));
  const auto at = text.find("rows: 3", text.find("K_left"));
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 7, "rows: 1000000000");
  dump(dir.file("huge.yaml"), text);
  const std::string msg = config_error(dir.file("huge.yaml"));
  EXPECT_NE(msg.find("huge.yaml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("K_left"), std::string::npos) << msg;
  EXPECT_NE(msg.find("3x3 matrix"), std::string::npos) << msg;
}

TEST(CalibrationFile, AFifoAnEmptyFileAndDeepNestingAreConfigErrorsInWords) {
  stereo::testing::TempDir dir;
  ASSERT_EQ(::mkfifo(dir.file("fifo.yaml").c_str(), 0600), 0);
  EXPECT_NE(config_error(dir.file("fifo.yaml")).find("not a regular file"), std::string::npos);
  dump(dir.file("empty.yaml"), "");
  EXPECT_NE(config_error(dir.file("empty.yaml")).find("empty.yaml' is empty"), std::string::npos);
  dump(dir.file("deep.yaml"),
       "%YAML:1.0\na: " + std::string(50000, '{') + std::string(50000, '}') + "\n");
  const std::string msg = config_error(dir.file("deep.yaml"));
  EXPECT_NE(msg.find("deep.yaml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("nests deeper than 64 levels"), std::string::npos) << msg;
  dump(dir.file("big.yaml"), "%YAML:1.0\n# " + std::string(2 << 20, 'x') + "\n");
  EXPECT_NE(config_error(dir.file("big.yaml")).find("larger than 1 MiB"), std::string::npos);
}

TEST(CalibrationFile, ASecondYamlDirectiveIsRefusedBeforeOpenCVsParserLoopsOnIt) {
  // OpenCV 4.6's YAML parser never returns on this file (found by fuzz_calibration).
  stereo::testing::TempDir dir;
  dump(dir.file("two.yaml"), "%YAML:1.0\n---%YAML:1.0\n---\n- 1\n");
  const std::string msg = config_error(dir.file("two.yaml"));
  EXPECT_NE(msg.find("two.yaml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("second %YAML directive"), std::string::npos) << msg;
  // The file `mealassist calibrate` writes still reads.
  write_calibration(dir.file("c.yaml"), stereo::testing::tilted_rig());
  EXPECT_NO_THROW((void)read_calibration(dir.file("c.yaml")));
}

TEST(CalibrationFile, MissingOrImpossibleFieldsAreNamed) {
  stereo::testing::TempDir dir;
  write_calibration(dir.file("c.yaml"), stereo::testing::tilted_rig());
  const std::string good = slurp(dir.file("c.yaml"));
  struct Case {
    std::string from, to, field;
  };
  const Case cases[] = {
      {"K_left:", "K_leftx:", "'K_left'"},
      {"image_width: 640", "image_width: -3", "'image_width'"},
      {"pairs_used:", "pairs_usedx:", "'pairs_used'"},
      {"L_mm:", "Lx_mm:", "'angle_model.L_mm'"},
      {"roll_deg:", "rollx_deg:", "'angle_model.camera1_right.roll_deg'"},
  };
  for (const auto& c : cases) {
    std::string text = good;
    const auto at = text.find(c.from);
    ASSERT_NE(at, std::string::npos) << c.from;
    text.replace(at, c.from.size(), c.to);
    dump(dir.file("m.yaml"), text);
    const std::string msg = config_error(dir.file("m.yaml"));
    EXPECT_NE(msg.find(c.field), std::string::npos) << "expected " << c.field << " in: " << msg;
    EXPECT_NE(msg.find("m.yaml"), std::string::npos) << msg;
  }
  // R that is not a rotation (scaled by 2).
  StereoCalibration c = stereo::testing::tilted_rig();
  for (auto& v : c.R) v *= 2;
  write_calibration(dir.file("r.yaml"), c);
  EXPECT_NE(config_error(dir.file("r.yaml")).find("'R'"), std::string::npos);
  // Negative focal length.
  c = stereo::testing::tilted_rig();
  c.left.fx_px = -500;
  write_calibration(dir.file("f.yaml"), c);
  EXPECT_NE(config_error(dir.file("f.yaml")).find("K_left (fx)"), std::string::npos);
}

std::string write_error(const StereoCalibration& c, const std::string& path) {
  try {
    write_calibration(path, c);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no ConfigError)";
}

// The calibration of the same rig seen with left and right exchanged.
StereoCalibration swapped(const StereoCalibration& c) {
  StereoCalibration s = c;
  s.left = c.right;
  s.right = c.left;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      s.R[static_cast<size_t>(i * 3 + j)] = c.R[static_cast<size_t>(j * 3 + i)];
  for (int i = 0; i < 3; ++i) {
    s.T_mm[static_cast<size_t>(i)] = 0;
    for (int j = 0; j < 3; ++j)
      s.T_mm[static_cast<size_t>(i)] -=
          s.R[static_cast<size_t>(i * 3 + j)] * c.T_mm[static_cast<size_t>(j)];
  }
  s.angle = stereo::fit_angle_model(s);
  return s;
}

TEST(CalibrationFile, WriterRefusesABaselineUnder10mmAndWritesNothing) {
  stereo::testing::TempDir dir;
  StereoCalibration c = stereo::testing::tilted_rig();
  for (auto& t : c.T_mm) t *= 0.05;  // 6 mm: what the same images on both sides give (about 0)
  c.angle = stereo::fit_angle_model(c);
  const std::string msg = write_error(c, dir.file("c.yaml"));
  EXPECT_NE(msg.find("'T'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("6.00 mm"), std::string::npos) << msg;
  EXPECT_NE(msg.find("same images"), std::string::npos) << msg;
  EXPECT_FALSE(std::filesystem::exists(dir.file("c.yaml")));
}

TEST(CalibrationFile, WriterRefusesSwappedCamerasWithAHint) {
  stereo::testing::TempDir dir;
  const StereoCalibration s = swapped(stereo::testing::tilted_rig());
  EXPECT_GT(std::abs(std::remainder(s.angle.camera1.theta0_deg - 90.0, 360.0)), 135.0);  // faces -Z
  const std::string msg = write_error(s, dir.file("c.yaml"));
  EXPECT_NE(msg.find("theta0_deg"), std::string::npos) << msg;
  EXPECT_NE(msg.find("left and right swapped?"), std::string::npos) << msg;
  EXPECT_FALSE(std::filesystem::exists(dir.file("c.yaml")));
  // The rig itself, and a camera turned 40 deg, are accepted.
  StereoCalibration ok = stereo::testing::tilted_rig();
  ok.angle.camera2.theta0_deg = 130.0;
  EXPECT_TRUE(stereo::check_calibration(ok).ok()) << stereo::check_calibration(ok).what;
}

TEST(CalibrationFile, WriterRefusesADistortionOutOfBounds) {
  stereo::testing::TempDir dir;
  StereoCalibration c = stereo::testing::tilted_rig();
  c.right.distortion.k1 = 1e30;
  std::string msg = write_error(c, dir.file("c.yaml"));
  EXPECT_NE(msg.find("'D_right'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("k1 = 1e+30"), std::string::npos) << msg;
  c = stereo::testing::tilted_rig();
  c.left.distortion.k1 = -50.0;  // inside the bounds but the lens folds back inside the image
  msg = write_error(c, dir.file("c.yaml"));
  EXPECT_NE(msg.find("'D_left'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("cannot be inverted"), std::string::npos) << msg;
}

// Replaces the first number after `key` and then `after` in the file's text.
void replace_value(std::string& text, const std::string& key, const std::string& after,
                   const std::string& v) {
  const auto k = text.find(key);
  ASSERT_NE(k, std::string::npos) << key;
  const auto a = text.find(after, k);
  ASSERT_NE(a, std::string::npos) << after;
  const auto start = text.find_first_of("-0123456789", a + after.size());
  const auto end = text.find_first_of(",\n ]", start);
  text.replace(start, end - start, v);
}

TEST(CalibrationFile, ReaderRefusesImpossibleRigsNamingFileAndField) {
  stereo::testing::TempDir dir;
  write_calibration(dir.file("c.yaml"), stereo::testing::tilted_rig());
  const std::string good = slurp(dir.file("c.yaml"));
  struct Case {
    std::string key, after, value, expect;
  };
  const Case cases[] = {
      {"D_left", "data:", "1e30", "field 'D_left' has k1 = 1e+30"},
      {"D_right", "data:", "-2e3", "field 'D_right' has k1 = -2000"},
      {"T:", "data:", "0.5", "'T'"},  // T = (0.5, ~0, ~0) mm
      {"camera1_right", "theta0_deg:", "270.0",
       "'angle_model.camera1_right.theta0_deg' is 270.00 deg"},
      {"camera2_left", "phi0_deg:", "20", "'angle_model.camera2_left.phi0_deg'"},
  };
  for (const auto& c : cases) {
    std::string text = good;
    replace_value(text, c.key, c.after, c.value);
    if (c.key == "T:") {  // the other two components too
      replace_value(text, "T:", "data: [ 0.5,", "0");
      replace_value(text, "T:", "data: [ 0.5, 0,", "0");
    }
    dump(dir.file("m.yaml"), text);
    const std::string msg = config_error(dir.file("m.yaml"));
    EXPECT_NE(msg.find(c.expect), std::string::npos) << "expected " << c.expect << " in: " << msg;
    EXPECT_NE(msg.find("m.yaml"), std::string::npos) << msg;
  }
}

}  // namespace
}  // namespace mealassist::io

// ---- calibrations made elsewhere: OpenCV's stereo_calib sample (intrinsics.yml + extrinsics.yml)
// ----
namespace mealassist::io {
using stereo::StereoCalibration;

namespace {

// Writes the two files as OpenCV's samples/cpp/stereo_calib.cpp does: M1 D1 M2 D2, then R T
// (and R1 R2 P1 P2 Q, which the reader ignores), T in units of the board's squares.
void write_opencv_sample(const std::string& intr, const std::string& extr,
                         const StereoCalibration& c, double square_mm, int n_dist = 8) {
  auto k = [](const mealassist::stereo::CameraIntrinsics& i) -> cv::Mat {
    return (cv::Mat_<double>(3, 3) << i.fx_px, 0, i.cx_px, 0, i.fy_px, i.cy_px, 0, 0, 1);
  };
  auto d = [n_dist](const mealassist::stereo::CameraIntrinsics& i) {
    cv::Mat m = cv::Mat::zeros(1, n_dist, CV_64F);
    const double v[5] = {i.distortion.k1, i.distortion.k2, i.distortion.p1, i.distortion.p2,
                         i.distortion.k3};
    for (int j = 0; j < std::min(5, n_dist); ++j) m.at<double>(0, j) = v[j];
    return m;
  };
  cv::FileStorage fi(intr, cv::FileStorage::WRITE);
  fi << "M1" << k(c.left) << "D1" << d(c.left) << "M2" << k(c.right) << "D2" << d(c.right);
  fi.release();
  cv::FileStorage fe(extr, cv::FileStorage::WRITE);
  fe << "R" << cv::Mat(3, 3, CV_64F, const_cast<double*>(c.R.data())).clone();
  const cv::Mat t = (cv::Mat_<double>(3, 1) << c.T_mm[0] / square_mm, c.T_mm[1] / square_mm,
                     c.T_mm[2] / square_mm);
  fe << "T" << t << "R1" << cv::Mat::eye(3, 3, CV_64F) << "Q" << cv::Mat::eye(4, 4, CV_64F);
  fe.release();
}

}  // namespace

TEST(OpenCvStereoCalibration, TheSampleFilesReadWithTheStatedUnitAndTheAngleModelFitted) {
  stereo::testing::TempDir dir;
  const StereoCalibration c = stereo::testing::tilted_rig();
  write_opencv_sample(dir.file("intrinsics.yml"), dir.file("extrinsics.yml"), c, 25.0);
  EXPECT_TRUE(mealassist::io::is_opencv_stereo_intrinsics(dir.file("intrinsics.yml")));
  EXPECT_FALSE(mealassist::io::is_opencv_stereo_intrinsics(dir.file("extrinsics.yml")));
  const StereoCalibration r = mealassist::io::read_opencv_stereo_calibration(
      dir.file("intrinsics.yml"), dir.file("extrinsics.yml"), 640, 480, 25.0);
  EXPECT_DOUBLE_EQ(r.left.fx_px, c.left.fx_px);
  EXPECT_DOUBLE_EQ(r.right.distortion.k1, c.right.distortion.k1);
  for (size_t i = 0; i < 3; ++i) EXPECT_NEAR(r.T_mm[i], c.T_mm[i], 1e-9);
  // The angle model is fitted on load, as `mealassist calibrate` fits it.
  const auto fitted = mealassist::stereo::fit_angle_model(c);
  EXPECT_NEAR(r.angle.baseline_mm, fitted.baseline_mm, 1e-9);
  EXPECT_NEAR(r.angle.camera1.theta0_deg, fitted.camera1.theta0_deg, 1e-9);
}

TEST(OpenCvStereoCalibration, AMissingUnitOrImageSizeIsAskedFor) {
  stereo::testing::TempDir dir;
  write_opencv_sample(dir.file("i.yml"), dir.file("e.yml"), stereo::testing::tilted_rig(), 25.0);
  try {
    mealassist::io::read_opencv_stereo_calibration(dir.file("i.yml"), dir.file("e.yml"), 640, 480,
                                                   0.0);
    FAIL() << "accepted T without a unit";
  } catch (const mealassist::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("t_unit_mm"), std::string::npos) << e.what();
  }
  EXPECT_THROW(mealassist::io::read_opencv_stereo_calibration(dir.file("i.yml"), dir.file("e.yml"),
                                                              0, 0, 25.0),
               mealassist::ConfigError);
}

TEST(OpenCvStereoCalibration, ARationalModelWithNonZeroHigherTermsIsRefusedNamingTheField) {
  stereo::testing::TempDir dir;
  write_opencv_sample(dir.file("i.yml"), dir.file("e.yml"), stereo::testing::tilted_rig(), 25.0);
  cv::FileStorage fi(dir.file("i.yml"), cv::FileStorage::READ);
  cv::Mat m1, d1, m2, d2;
  fi["M1"] >> m1, fi["D1"] >> d1, fi["M2"] >> m2, fi["D2"] >> d2;
  fi.release();
  d2.at<double>(0, 7) = 0.01;  // k6
  cv::FileStorage fo(dir.file("i.yml"), cv::FileStorage::WRITE);
  fo << "M1" << m1 << "D1" << d1 << "M2" << m2 << "D2" << d2;
  fo.release();
  try {
    mealassist::io::read_opencv_stereo_calibration(dir.file("i.yml"), dir.file("e.yml"), 640, 480,
                                                   25.0);
    FAIL();
  } catch (const mealassist::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("D2"), std::string::npos) << e.what();
  }
}

TEST(OpenCvStereoCalibration, AWebcamLensThatFoldsInItsCornersIsKeptWithThoseCornersInvalid) {
  // As a 10-frame OpenCV calibration of a 1280x720 webcam gave: a large negative k3.
  stereo::testing::TempDir dir;
  StereoCalibration c = stereo::testing::tilted_rig();
  for (auto* cam : {&c.left, &c.right}) {
    cam->width_px = 1280, cam->height_px = 720, cam->fx_px = cam->fy_px = 900.0;
    cam->cx_px = 640, cam->cy_px = 360, cam->distortion = {0.1, -0.2, 0.0, 0.0, -4.0};
  }
  write_opencv_sample(dir.file("i.yml"), dir.file("e.yml"), c, 1.0, 5);
  const StereoCalibration r = mealassist::io::read_opencv_stereo_calibration(
      dir.file("i.yml"), dir.file("e.yml"), 1280, 720, 1.0);
  mealassist::stereo::NormalizedPoint ideal;
  EXPECT_FALSE(
      mealassist::stereo::pixel_to_normalized(r.left, {0.0, 0.0}, ideal));  // past the fold
  EXPECT_TRUE(mealassist::stereo::pixel_to_normalized(r.left, {640.0, 360.0}, ideal));
}

}  // namespace mealassist::io
