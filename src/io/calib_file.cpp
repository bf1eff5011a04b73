#include "mealassist/io/calib_file.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <opencv2/core.hpp>

#include "mealassist/common/error.hpp"
#include "mealassist/io/checked_file.hpp"

namespace mealassist::io {

using stereo::AngleCameraParams;
using stereo::CameraIntrinsics;
using stereo::StereoCalibration;

namespace {

cv::Mat k_matrix(const CameraIntrinsics& c) {
  return (cv::Mat_<double>(3, 3) << c.fx_px, 0, c.cx_px, 0, c.fy_px, c.cy_px, 0, 0, 1);
}
cv::Mat d_matrix(const CameraIntrinsics& c) {
  const auto& d = c.distortion;
  return (cv::Mat_<double>(1, 5) << d.k1, d.k2, d.p1, d.p2, d.k3);
}

void write_angle_camera(cv::FileStorage& fs, const std::string& name, const AngleCameraParams& p) {
  fs << name << "{";
  fs << "alpha_deg" << p.alpha_deg << "beta_deg" << p.beta_deg << "theta0_deg" << p.theta0_deg
     << "phi0_deg" << p.phi0_deg << "roll_deg" << p.roll_deg << "centre_x_px" << p.centre_x_px
     << "centre_y_px" << p.centre_y_px;
  fs << "}";
}

class Reader {
 public:
  explicit Reader(std::string path) : path_(std::move(path)) {}
  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw ConfigError("calibration file '" + path_ + "': field '" + field + "' " + what);
  }
  double num(const cv::FileNode& parent, const std::string& key, const std::string& field) const {
    const cv::FileNode n = parent[key];
    if (n.empty() || n.isNone()) fail(field, "is missing");
    if (!n.isReal() && !n.isInt()) fail(field, "is not a number");
    const double v = static_cast<double>(n);
    if (!std::isfinite(v)) fail(field, "is not finite");
    return v;
  }
  cv::Mat mat(const cv::FileNode& root, const std::string& key, int rows, int cols) const {
    const cv::FileNode n = root[key];
    if (n.empty() || n.isNone()) fail(key, "is missing");
    // The declared size is checked before OpenCV allocates it (a file may declare 10^9 rows).
    const std::string shape =
        "must be a " + std::to_string(rows) + "x" + std::to_string(cols) + " matrix";
    if (n.isMap()) {
      const cv::FileNode nr = n["rows"], nc = n["cols"];
      if (!nr.isInt() || !nc.isInt()) fail(key, shape);
      const long long declared_rows = static_cast<int>(nr), declared_cols = static_cast<int>(nc);
      if (declared_rows < 1 || declared_cols < 1 ||
          declared_rows * declared_cols != static_cast<long long>(rows) * cols)
        fail(key, shape);
    }
    cv::Mat m;
    try {
      n >> m;
    } catch (const cv::Exception&) {
      fail(key, "is not an OpenCV matrix");
    }
    if (m.empty() || m.total() != static_cast<size_t>(rows * cols) || m.channels() != 1)
      fail(key, shape);
    m.convertTo(m, CV_64F);
    m = m.reshape(1, rows);
    for (int i = 0; i < rows; ++i)
      for (int j = 0; j < cols; ++j)
        if (!std::isfinite(m.at<double>(i, j))) fail(key, "holds a non-finite value");
    return m;
  }
  void positive(double v, const std::string& field) const {
    if (!(v > 0)) fail(field, "must be positive");
  }

 private:
  std::string path_;
};

CameraIntrinsics read_camera(const Reader& r, const cv::FileNode& root, const std::string& side,
                             int w, int h) {
  const cv::Mat k = r.mat(root, "K_" + side, 3, 3);
  const cv::Mat d = r.mat(root, "D_" + side, 1, 5);
  CameraIntrinsics c;
  c.width_px = w;
  c.height_px = h;
  c.fx_px = k.at<double>(0, 0);
  c.fy_px = k.at<double>(1, 1);
  c.cx_px = k.at<double>(0, 2);
  c.cy_px = k.at<double>(1, 2);
  r.positive(c.fx_px, "K_" + side + " (fx)");
  r.positive(c.fy_px, "K_" + side + " (fy)");
  if (c.cx_px < 0 || c.cx_px > w || c.cy_px < 0 || c.cy_px > h)
    r.fail("K_" + side, "has a principal point outside the image");
  c.distortion = {d.at<double>(0, 0), d.at<double>(0, 1), d.at<double>(0, 2), d.at<double>(0, 3),
                  d.at<double>(0, 4)};
  return c;
}

AngleCameraParams read_angle_camera(const Reader& r, const cv::FileNode& am,
                                    const std::string& name) {
  const cv::FileNode n = am[name];
  const std::string f = "angle_model." + name;
  if (n.empty() || !n.isMap()) r.fail(f, "is missing");
  AngleCameraParams p;
  p.alpha_deg = r.num(n, "alpha_deg", f + ".alpha_deg");
  p.beta_deg = r.num(n, "beta_deg", f + ".beta_deg");
  p.theta0_deg = r.num(n, "theta0_deg", f + ".theta0_deg");
  p.phi0_deg = r.num(n, "phi0_deg", f + ".phi0_deg");
  p.roll_deg = r.num(n, "roll_deg", f + ".roll_deg");
  p.centre_x_px = r.num(n, "centre_x_px", f + ".centre_x_px");
  p.centre_y_px = r.num(n, "centre_y_px", f + ".centre_y_px");
  if (!(p.alpha_deg > 0 && p.alpha_deg < 180)) r.fail(f + ".alpha_deg", "must lie in (0, 180)");
  if (!(p.beta_deg > 0 && p.beta_deg < 180)) r.fail(f + ".beta_deg", "must lie in (0, 180)");
  return p;
}

}  // namespace

void write_calibration(const std::string& path, const StereoCalibration& c) {
  if (const auto problem = stereo::check_calibration(c); !problem.ok())
    throw ConfigError("refusing to write calibration file '" + path + "': field '" + problem.field +
                      "' " + problem.what);
  {
    std::error_code ec;
    const auto parent = std::filesystem::path(path).parent_path();
    if (!parent.empty() && !std::filesystem::is_directory(parent, ec))
      throw IoError("cannot write calibration file '" + path + "': directory '" + parent.string() +
                    "' does not exist");
    std::ofstream probe(path, std::ios::app);  // fails on permissions without OpenCV's log noise
    if (!probe) throw IoError("cannot write calibration file '" + path + "'");
  }
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception&) {
  }
  if (!fs.isOpened()) throw IoError("cannot write calibration file '" + path + "'");
  fs.writeComment(
      "mealassist stereo calibration. Left camera frame: x right, y down, z forward (mm);\n"
      "p_right = R * p_left + T. Rig frame: origin midway between the cameras, X toward\n"
      "the left camera, Y up, Z forward. angle_model: camera1 = right (X = -L/2),\n"
      "camera2 = left (X = +L/2), fitted from K, D, R, T (see docs/stereo.md).");
  fs << "image_width" << c.left.width_px << "image_height" << c.left.height_px;
  fs << "K_left" << k_matrix(c.left) << "D_left" << d_matrix(c.left);
  fs << "K_right" << k_matrix(c.right) << "D_right" << d_matrix(c.right);
  fs << "R" << cv::Mat(3, 3, CV_64F, const_cast<double*>(c.R.data()));
  fs << "T" << cv::Mat(3, 1, CV_64F, const_cast<double*>(c.T_mm.data()));
  fs << "rms_reprojection_px" << c.rms_reprojection_px << "rms_epipolar_px" << c.rms_epipolar_px
     << "opencv_sample_epipolar_px" << c.opencv_sample_epipolar_px << "pairs_used" << c.pairs_used;
  fs << "angle_model"
     << "{";
  fs << "L_mm" << c.angle.baseline_mm;
  write_angle_camera(fs, "camera1_right", c.angle.camera1);
  write_angle_camera(fs, "camera2_left", c.angle.camera2);
  fs << "}";
  fs.release();
}

namespace {

// The file's text, checked before OpenCV's parser sees it: a regular file (a FIFO would block),
// at most kMaxCalibrationFileBytes, not empty, not nested deeper than the parser survives, and
// one document: OpenCV 4.6's YAML parser loops for ever on a second `%YAML` directive (found by
// fuzz_calibration: "%YAML:1.0\n---%YAML:1.0\n---\n-\n"), and no file it writes has one.
std::string calibration_text(const std::string& path) {
  const std::string where = "calibration file '" + path + "' ";
  if (const std::string p = regular_file_problem(path, kMaxCalibrationFileBytes);
      p == "no such file")
    throw ConfigError(where + "does not exist");
  else if (!p.empty())
    throw ConfigError(where + p);
  std::string text;
  try {
    text = read_regular_text(path, "calibration file", kMaxCalibrationFileBytes);
  } catch (const IoError& e) {
    throw ConfigError(e.what());
  }
  if (text.find_first_not_of(" \t\r\n") == std::string::npos)
    throw ConfigError(where + "is empty (expected the YAML that `mealassist calibrate` writes)");
  if (const std::string p = markup_nesting_problem(text); !p.empty())
    throw ConfigError(where + "is refused: " + p);
  if (text.find("%YAML", 1) != std::string::npos)
    throw ConfigError(where +
                      "is refused: a second %YAML directive (one YAML document expected, "
                      "the directive only on the first line)");
  return text;
}

// The checked text through OpenCV's parser; a map at its root, or a ConfigError naming the file.
cv::FileStorage open_text(const std::string& path, const std::string& text) {
  cv::FileStorage fs;
  try {
    fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_AUTO);
  } catch (const cv::Exception& e) {
    throw ConfigError("calibration file '" + path +
                      "' is not valid YAML (OpenCV's parser: " + e.err + ")");
  } catch (const std::exception&) {  // its YAML parser also throws std::length_error
    throw ConfigError("calibration file '" + path +
                      "' is not valid YAML (OpenCV's parser failed on it)");
  }
  if (!fs.isOpened()) throw ConfigError("calibration file '" + path + "' cannot be parsed");
  if (!fs.root().isMap()) throw ConfigError("calibration file '" + path + "' holds no YAML map");
  return fs;
}

}  // namespace

StereoCalibration read_calibration(const std::string& path) {
  const std::string text = calibration_text(path);
  const cv::FileStorage fs = open_text(path, text);
  const Reader r(path);
  const cv::FileNode root = fs.root();
  const double w = r.num(root, "image_width", "image_width");
  const double h = r.num(root, "image_height", "image_height");
  if (!(w >= 1 && w <= 100000 && w == std::floor(w)))
    r.fail("image_width", "must be a whole positive number");
  if (!(h >= 1 && h <= 100000 && h == std::floor(h)))
    r.fail("image_height", "must be a whole positive number");
  StereoCalibration c;
  c.left = read_camera(r, root, "left", static_cast<int>(w), static_cast<int>(h));
  c.right = read_camera(r, root, "right", static_cast<int>(w), static_cast<int>(h));
  const cv::Mat R = r.mat(root, "R", 3, 3);
  const cv::Mat T = r.mat(root, "T", 3, 1);
  const cv::Mat should_be_identity = R * R.t();
  if (cv::norm(should_be_identity - cv::Mat::eye(3, 3, CV_64F)) > 1e-6 || cv::determinant(R) < 0)
    r.fail("R", "is not a rotation matrix");
  for (int i = 0; i < 9; ++i) c.R[static_cast<size_t>(i)] = R.at<double>(i / 3, i % 3);
  for (int i = 0; i < 3; ++i) c.T_mm[static_cast<size_t>(i)] = T.at<double>(i, 0);
  if (!(cv::norm(T) > 1e-6)) r.fail("T", "is zero (the cameras would coincide)");
  c.rms_reprojection_px = r.num(root, "rms_reprojection_px", "rms_reprojection_px");
  c.rms_epipolar_px = r.num(root, "rms_epipolar_px", "rms_epipolar_px");
  if (!root["opencv_sample_epipolar_px"].empty())  // optional (informational)
    c.opencv_sample_epipolar_px =
        r.num(root, "opencv_sample_epipolar_px", "opencv_sample_epipolar_px");
  c.pairs_used = static_cast<int>(r.num(root, "pairs_used", "pairs_used"));
  const cv::FileNode am = root["angle_model"];
  if (am.empty() || !am.isMap()) r.fail("angle_model", "is missing");
  c.angle.baseline_mm = r.num(am, "L_mm", "angle_model.L_mm");
  r.positive(c.angle.baseline_mm, "angle_model.L_mm");
  c.angle.width_px = c.left.width_px;
  c.angle.height_px = c.left.height_px;
  c.angle.camera1 = read_angle_camera(r, am, "camera1_right");
  c.angle.camera2 = read_angle_camera(r, am, "camera2_left");
  if (const auto problem = stereo::check_calibration(c); !problem.ok())
    r.fail(problem.field, problem.what);
  return c;
}

namespace {

// The first of the names present in the map.
std::string first_present(const cv::FileNode& root, std::initializer_list<const char*> names) {
  for (const char* n : names)
    if (!root[n].empty() && !root[n].isNone()) return n;
  return *names.begin();
}

CameraIntrinsics opencv_camera(const Reader& r, const cv::FileNode& root, int k, int w, int h) {
  const std::string idx = std::to_string(k);
  const std::string kname = first_present(
      root, {("M" + idx).c_str(), ("K" + idx).c_str(), ("cameraMatrix" + idx).c_str()});
  const std::string dname =
      first_present(root, {("D" + idx).c_str(), ("distCoeffs" + idx).c_str()});
  const cv::Mat km = r.mat(root, kname, 3, 3);
  const cv::FileNode dn = root[dname];
  if (dn.empty()) r.fail(dname, "is missing");
  cv::Mat d;
  try {
    dn >> d;
  } catch (const cv::Exception&) {
    r.fail(dname, "is not an OpenCV matrix");
  }
  const int n = static_cast<int>(d.total());
  if (d.empty() || d.channels() != 1 || (n != 4 && n != 5 && n != 8 && n != 12 && n != 14))
    r.fail(dname, "must hold 4, 5, 8, 12 or 14 distortion coefficients");
  d.convertTo(d, CV_64F);
  d = d.reshape(1, 1);
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(d.at<double>(0, i))) r.fail(dname, "holds a non-finite value");
  for (int i = 5; i < n; ++i)
    if (d.at<double>(0, i) != 0.0)
      r.fail(dname,
             "uses coefficient " + std::to_string(i + 1) +
                 " (rational, thin-prism or tilt model), which this program cannot represent: "
                 "calibrate with the 5-coefficient model (or `mealassist calibrate`)");
  CameraIntrinsics c;
  c.width_px = w;
  c.height_px = h;
  c.fx_px = km.at<double>(0, 0);
  c.fy_px = km.at<double>(1, 1);
  c.cx_px = km.at<double>(0, 2);
  c.cy_px = km.at<double>(1, 2);
  r.positive(c.fx_px, kname + " (fx)");
  r.positive(c.fy_px, kname + " (fy)");
  if (c.cx_px < 0 || c.cx_px > w || c.cy_px < 0 || c.cy_px > h)
    r.fail(kname, "has its principal point outside a " + std::to_string(w) + "x" +
                      std::to_string(h) + " image (is the stated image size the calibrated one?)");
  auto at = [&](int i) { return i < n ? d.at<double>(0, i) : 0.0; };
  c.distortion = {at(0), at(1), at(2), at(3), at(4)};
  return c;
}

}  // namespace

bool is_opencv_stereo_intrinsics(const std::string& path) {
  try {
    const std::string text = calibration_text(path);
    const cv::FileStorage fs = open_text(path, text);
    const cv::FileNode root = fs.root();
    return !root["M1"].empty() || !root["K1"].empty() || !root["cameraMatrix1"].empty();
  } catch (const ConfigError&) {
    return false;
  }
}

StereoCalibration read_opencv_stereo_calibration(const std::string& intrinsics_path,
                                                 const std::string& extrinsics_path, int width_px,
                                                 int height_px, double t_unit_mm) {
  if (!(width_px >= 1 && height_px >= 1 && width_px <= 100000 && height_px <= 100000))
    throw ConfigError("calibration: the image size must be stated (width and height in px)");
  if (!(std::isfinite(t_unit_mm) && t_unit_mm > 0 && t_unit_mm <= 10000))
    throw ConfigError(
        "calibration file '" + extrinsics_path +
        "': state the unit of T (calibration.t_unit_mm, millimetres per unit: the square "
        "size the board was calibrated with, e.g. 25 for 25 mm squares given as 1)");
  const std::string itext = calibration_text(intrinsics_path);
  const cv::FileStorage ifs = open_text(intrinsics_path, itext);
  const Reader ri(intrinsics_path);
  StereoCalibration c;
  c.left = opencv_camera(ri, ifs.root(), 1, width_px, height_px);
  c.right = opencv_camera(ri, ifs.root(), 2, width_px, height_px);
  const std::string etext = calibration_text(extrinsics_path);
  const cv::FileStorage efs = open_text(extrinsics_path, etext);
  const Reader re(extrinsics_path);
  const cv::Mat R = re.mat(efs.root(), "R", 3, 3);
  const cv::Mat T = re.mat(efs.root(), "T", 3, 1);
  if (cv::norm(R * R.t() - cv::Mat::eye(3, 3, CV_64F)) > 1e-6 || cv::determinant(R) < 0)
    re.fail("R", "is not a rotation matrix");
  for (int i = 0; i < 9; ++i) c.R[static_cast<size_t>(i)] = R.at<double>(i / 3, i % 3);
  for (int i = 0; i < 3; ++i) c.T_mm[static_cast<size_t>(i)] = T.at<double>(i, 0) * t_unit_mm;
  if (!(cv::norm(T) > 1e-9)) re.fail("T", "is zero (the cameras would coincide)");
  c.angle = stereo::fit_angle_model(c);
  if (const auto problem = stereo::check_calibration(c); !problem.ok())
    throw ConfigError("calibration '" + intrinsics_path + "' + '" + extrinsics_path + "': field '" +
                      problem.field + "' " + problem.what);
  return c;
}

}  // namespace mealassist::io
