#include "mealassist/stereo/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <utility>

#include "mat3.hpp"
#include "mealassist/stereo/model.hpp"

namespace mealassist::stereo {

using namespace detail;

RigFrame rig_frame(const StereoCalibration& calib) {
  const V3 c_right = scale(mul_t(calib.R, calib.T_mm), -1.0);  // right centre, left frame
  const V3 ex = normalized(scale(c_right, -1.0));
  const V3 up_left{0, -1, 0};
  const V3 up_right = {-calib.R[3], -calib.R[4], -calib.R[5]};  // R^T * (0, -1, 0)
  V3 up = scale(add(up_left, up_right), 0.5);
  up = sub(up, scale(ex, dot(up, ex)));
  const V3 ey = normalized(up);
  const V3 ez = cross(ex, ey);
  RigFrame f;
  f.R_rig_from_left = {ex[0], ex[1], ex[2], ey[0], ey[1], ey[2], ez[0], ez[1], ez[2]};
  f.origin_left_mm = scale(c_right, 0.5);
  return f;
}

namespace {

// Y-X-Z angles of a camera-to-rig rotation (see fit_angle_model).
void decompose(const M3& cam_to_rig, AngleCameraParams& p) {
  const M3 n = mul(cam_to_rig, kCamToRigAxes);  // = Ry(a) Rx(e) Rz(g)
  const double e = std::asin(std::clamp(n[5], -1.0, 1.0));
  const double a = std::atan2(n[2], n[8]);
  const M3 q = mul(transpose(rot_x(e)), mul(transpose(rot_y(a)), n));  // = Rz(g)
  const double g = std::atan2(q[3], q[0]);
  p.theta0_deg = 90.0 + a / kDeg;
  p.phi0_deg = 90.0 - e / kDeg;
  p.roll_deg = g / kDeg;
}

M3 cam_to_rig(const AngleCameraParams& p) {
  return mul(rot_y((p.theta0_deg - 90.0) * kDeg),
             mul(rot_x((90.0 - p.phi0_deg) * kDeg), mul(rot_z(p.roll_deg * kDeg), kCamToRigAxes)));
}

void fill_view_angles(const CameraIntrinsics& cam, AngleCameraParams& p) {
  p.alpha_deg = 2.0 * std::atan(cam.width_px / (2.0 * cam.fx_px)) / kDeg;
  p.beta_deg = 2.0 * std::atan(cam.height_px / (2.0 * cam.fy_px)) / kDeg;
  p.centre_x_px = cam.cx_px;
  p.centre_y_px = cam.cy_px;
}

}  // namespace

AngleModelParams fit_angle_model(const StereoCalibration& calib) {
  const RigFrame f = rig_frame(calib);
  AngleModelParams a;
  a.baseline_mm = norm(calib.T_mm);
  a.width_px = calib.left.width_px;
  a.height_px = calib.left.height_px;
  decompose(mul(f.R_rig_from_left, transpose(calib.R)), a.camera1);  // right camera
  decompose(f.R_rig_from_left, a.camera2);                           // left camera
  fill_view_angles(calib.right, a.camera1);
  fill_view_angles(calib.left, a.camera2);
  return a;
}

StereoCalibration calibration_from_angle_model(const AngleModelParams& params,
                                               const LensDistortion& left_lens,
                                               const LensDistortion& right_lens) {
  auto intrinsics = [&](const AngleCameraParams& p, const LensDistortion& lens) {
    CameraIntrinsics c;
    c.width_px = params.width_px;
    c.height_px = params.height_px;
    c.fx_px = params.width_px / (2.0 * std::tan(p.alpha_deg * kDeg / 2.0));
    c.fy_px = params.height_px / (2.0 * std::tan(p.beta_deg * kDeg / 2.0));
    c.cx_px = p.centre_x_px;
    c.cy_px = p.centre_y_px;
    c.distortion = lens;
    return c;
  };
  StereoCalibration c;
  c.left = intrinsics(params.camera2, left_lens);
  c.right = intrinsics(params.camera1, right_lens);
  const M3 m1 = cam_to_rig(params.camera1), m2 = cam_to_rig(params.camera2);
  c.R = mul(transpose(m1), m2);
  c.T_mm = mul_t(m1, V3{params.baseline_mm, 0, 0});
  c.angle = fit_angle_model(c);
  return c;
}

StereoCalibration thesis_hardware() {
  AngleModelParams p;
  p.baseline_mm = 232.28;
  p.width_px = 640;
  p.height_px = 480;
  p.camera1 = {51.48, 39.30, 90.49, 90.0, 0.0, 320.0, 240.0};
  p.camera2 = {51.48, 39.30, 90.57, 90.0, 0.0, 320.0, 240.0};
  const LensDistortion left{-0.150, 0.060, 0.0005, -0.0003, 0.0};
  const LensDistortion right{-0.140, 0.050, -0.0004, 0.0002, 0.0};
  StereoCalibration c = calibration_from_angle_model(p, left, right);
  // alpha and beta are the view angles of the real (barrel-distorted) image: the image edge
  // sees the ray at alpha / 2. Choose the focal lengths accordingly.
  auto focal = [](double half_px, double half_angle_deg, const LensDistortion& d) {
    const double t = std::tan(half_angle_deg * kDeg);
    return half_px / (t * (1.0 + t * t * (d.k1 + t * t * (d.k2 + t * t * d.k3))));
  };
  c.left.fx_px = focal(320.0, p.camera2.alpha_deg / 2, left);
  c.left.fy_px = focal(240.0, p.camera2.beta_deg / 2, left);
  c.right.fx_px = focal(320.0, p.camera1.alpha_deg / 2, right);
  c.right.fy_px = focal(240.0, p.camera1.beta_deg / 2, right);
  c.angle = fit_angle_model(c);
  return c;
}

AngleModelParams thesis_linear_params(const StereoCalibration& calib) {
  AngleModelParams a = calib.angle;
  auto view = [](const CameraIntrinsics& cam, AngleCameraParams& p) {
    NormalizedPoint l, r, t, b;
    const bool ok = pixel_to_normalized(cam, {-0.5, cam.cy_px}, l) &&
                    pixel_to_normalized(cam, {cam.width_px - 0.5, cam.cy_px}, r) &&
                    pixel_to_normalized(cam, {cam.cx_px, -0.5}, t) &&
                    pixel_to_normalized(cam, {cam.cx_px, cam.height_px - 0.5}, b);
    if (!ok) return;  // keep the pinhole view angles
    p.alpha_deg = (std::atan(r.x) - std::atan(l.x)) / kDeg;
    p.beta_deg = (std::atan(b.y) - std::atan(t.y)) / kDeg;
  };
  view(calib.right, a.camera1);
  view(calib.left, a.camera2);
  return a;
}

std::vector<std::array<double, 3>> board_points(int cols, int rows, double square_mm) {
  std::vector<std::array<double, 3>> pts;
  pts.reserve(static_cast<size_t>(cols * rows));
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) pts.push_back({c * square_mm, r * square_mm, 0.0});
  return pts;
}

StereoCalibration calibrate_stereo(const ChessboardObservations& obs, int min_pairs) {
  const size_t n_corners = static_cast<size_t>(obs.board_cols * obs.board_rows);
  if (obs.board_cols < 2 || obs.board_rows < 2 || !(obs.square_mm > 0))
    throw std::invalid_argument(
        "chessboard needs at least 2x2 inner corners and a positive square size");
  if (obs.width_px <= 0 || obs.height_px <= 0) throw std::invalid_argument("image size not set");
  if (obs.left.size() != obs.right.size())
    throw std::invalid_argument("left and right observation counts differ");
  if (static_cast<int>(obs.left.size()) < min_pairs)
    throw std::invalid_argument("only " + std::to_string(obs.left.size()) +
                                " usable image pairs; calibration needs at least " +
                                std::to_string(min_pairs));
  std::vector<cv::Point3f> board;
  for (const auto& p : board_points(obs.board_cols, obs.board_rows, obs.square_mm))
    board.emplace_back(static_cast<float>(p[0]), static_cast<float>(p[1]),
                       static_cast<float>(p[2]));
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> img_l, img_r;
  for (size_t i = 0; i < obs.left.size(); ++i) {
    if (obs.left[i].size() != n_corners || obs.right[i].size() != n_corners)
      throw std::invalid_argument("pair " + std::to_string(i) + " does not have " +
                                  std::to_string(n_corners) + " corners in both images");
    object.push_back(board);
    std::vector<cv::Point2f> l, r;
    for (size_t k = 0; k < n_corners; ++k) {
      l.emplace_back(static_cast<float>(obs.left[i][k].x_px),
                     static_cast<float>(obs.left[i][k].y_px));
      r.emplace_back(static_cast<float>(obs.right[i][k].x_px),
                     static_cast<float>(obs.right[i][k].y_px));
    }
    img_l.push_back(std::move(l));
    img_r.push_back(std::move(r));
  }
  const cv::Size size(obs.width_px, obs.height_px);
  const cv::TermCriteria crit(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-9);
  cv::Mat k1, d1, k2, d2, rv, tv;
  cv::calibrateCamera(object, img_l, size, k1, d1, rv, tv, 0, crit);
  cv::calibrateCamera(object, img_r, size, k2, d2, rv, tv, 0, crit);
  cv::Mat R, T, E, F;
  const double rms = cv::stereoCalibrate(object, img_l, img_r, k1, d1, k2, d2, size, R, T, E, F,
                                         cv::CALIB_USE_INTRINSIC_GUESS, crit);
  auto to_intr = [&](const cv::Mat& k, const cv::Mat& d) {
    CameraIntrinsics c;
    c.width_px = obs.width_px;
    c.height_px = obs.height_px;
    c.fx_px = k.at<double>(0, 0);
    c.fy_px = k.at<double>(1, 1);
    c.cx_px = k.at<double>(0, 2);
    c.cy_px = k.at<double>(1, 2);
    const cv::Mat dd = d.reshape(1, 1);
    auto at = [&](int i) { return i < dd.cols ? dd.at<double>(0, i) : 0.0; };
    c.distortion = {at(0), at(1), at(2), at(3), at(4)};
    return c;
  };
  StereoCalibration out;
  out.left = to_intr(k1, d1);
  out.right = to_intr(k2, d2);
  for (int i = 0; i < 9; ++i) out.R[static_cast<size_t>(i)] = R.at<double>(i / 3, i % 3);
  for (int i = 0; i < 3; ++i) out.T_mm[static_cast<size_t>(i)] = T.at<double>(i, 0);
  out.rms_reprojection_px = rms;
  out.pairs_used = static_cast<int>(obs.left.size());
  out.angle = fit_angle_model(out);
  // RMS epipolar error over every corner pair, measured by the calibrated pinhole model.
  const PinholeStereoModel model(out);
  double sum = 0;
  int n = 0;
  for (size_t i = 0; i < obs.left.size(); ++i)
    for (size_t k = 0; k < n_corners; ++k) {
      const StereoMeasurement m = model.triangulate(obs.left[i][k], obs.right[i][k]);
      if (!m.ok()) continue;
      sum += m.epipolar_px * m.epipolar_px;
      ++n;
    }
  out.rms_epipolar_px = n ? std::sqrt(sum / n) : 0.0;
  // The figure OpenCV's samples/cpp/stereo_calib.cpp prints ("average epipolar err"): per
  // corner, the distances of both undistorted points from the other's epipolar line, summed.
  double sum_cv = 0;
  size_t n_cv = 0;
  for (size_t i = 0; i < img_l.size(); ++i) {
    std::vector<cv::Point2f> ul, ur;
    std::vector<cv::Vec3f> lines_l, lines_r;
    cv::undistortPoints(img_l[i], ul, k1, d1, cv::noArray(), k1);
    cv::undistortPoints(img_r[i], ur, k2, d2, cv::noArray(), k2);
    cv::computeCorrespondEpilines(ul, 1, F, lines_l);  // lines in the right image
    cv::computeCorrespondEpilines(ur, 2, F, lines_r);  // lines in the left image
    for (size_t k = 0; k < ul.size(); ++k) {
      sum_cv += std::abs(ul[k].x * lines_r[k][0] + ul[k].y * lines_r[k][1] + lines_r[k][2]) +
                std::abs(ur[k].x * lines_l[k][0] + ur[k].y * lines_l[k][1] + lines_l[k][2]);
      ++n_cv;
    }
  }
  out.opencv_sample_epipolar_px = n_cv ? sum_cv / static_cast<double>(n_cv) : 0.0;
  return out;
}

namespace {

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

CalibrationProblem check_lens(const CameraIntrinsics& cam, const std::string& side) {
  const std::string field = "D_" + side;
  const LensDistortion& d = cam.distortion;
  const double radial[] = {d.k1, d.k2, d.k3};
  const char* radial_name[] = {"k1", "k2", "k3"};
  for (int i = 0; i < 3; ++i)
    if (!(std::abs(radial[i]) <= kMaxRadialCoeff))
      return {field, std::string("has ") + radial_name[i] + " = " + fmt("%g", radial[i]) +
                         ", outside -" + fmt("%g", kMaxRadialCoeff) + ".." +
                         fmt("%g", kMaxRadialCoeff) + " (not a real lens)"};
  if (!(std::abs(d.p1) <= kMaxTangentialCoeff) || !(std::abs(d.p2) <= kMaxTangentialCoeff))
    return {field, "has p1 = " + fmt("%g", d.p1) + ", p2 = " + fmt("%g", d.p2) + ", outside -" +
                       fmt("%g", kMaxTangentialCoeff) + ".." + fmt("%g", kMaxTangentialCoeff) +
                       " (not a real lens)"};
  if (!(cam.fx_px > 0) || !(cam.fy_px > 0) || cam.width_px < 1 || cam.height_px < 1) return {};
  // A lens model that folds over near the image corners (a large k3 from a few-frame
  // calibration) is kept: the pixels beyond the fold are outside its valid region, and a
  // triangulation there says so (kOutsideImage). It must hold over the middle half of the
  // image (the face is there), else the calibration is refused.
  const double w = cam.width_px - 1.0, h = cam.height_px - 1.0;
  for (const PixelPoint p :
       {PixelPoint{w / 2, h / 2}, PixelPoint{w / 4, h / 4}, PixelPoint{3 * w / 4, h / 4},
        PixelPoint{w / 4, 3 * h / 4}, PixelPoint{3 * w / 4, 3 * h / 4}, PixelPoint{w / 4, h / 2},
        PixelPoint{3 * w / 4, h / 2}, PixelPoint{w / 2, h / 4}, PixelPoint{w / 2, 3 * h / 4}}) {
    NormalizedPoint ideal;
    if (!pixel_to_normalized(cam, p, ideal))
      return {field, "cannot be inverted at pixel (" + fmt("%.0f", p.x_px) + ", " +
                         fmt("%.0f", p.y_px) +
                         "): the lens model breaks down inside the middle of the image"};
  }
  return {};
}

CalibrationProblem check_axis(const AngleCameraParams& p, const std::string& name,
                              const char* side) {
  const std::string f = "angle_model." + name;
  const double yaw_off = std::remainder(p.theta0_deg - 90.0, 360.0);
  const double pitch_off = std::remainder(p.phi0_deg - 90.0, 360.0);
  const std::string hint = std::string(": the ") + side +
                           " camera faces away from the rig's forward direction (more than " +
                           fmt("%.0f", kMaxAxisOffForwardDeg) +
                           " deg from 90); left and right swapped?";
  if (!std::isfinite(yaw_off) || std::abs(yaw_off) > kMaxAxisOffForwardDeg)
    return {f + ".theta0_deg", "is " + fmt("%.2f", p.theta0_deg) + " deg" + hint};
  if (!std::isfinite(pitch_off) || std::abs(pitch_off) > kMaxAxisOffForwardDeg)
    return {f + ".phi0_deg", "is " + fmt("%.2f", p.phi0_deg) + " deg" + hint};
  return {};
}

}  // namespace

CalibrationProblem check_calibration(const StereoCalibration& calib) {
  for (const auto& [cam, side] : {std::pair{&calib.left, "left"}, std::pair{&calib.right, "right"}})
    if (auto p = check_lens(*cam, side); !p.ok()) return p;
  const double t = norm(V3{calib.T_mm[0], calib.T_mm[1], calib.T_mm[2]});
  if (!(t >= kMinBaselineMm))
    return {"T",
            "gives a baseline of " + fmt("%.2f", t) + " mm, under " + fmt("%.0f", kMinBaselineMm) +
                " mm: the cameras (nearly) coincide (the same images given for left and right?)"};
  if (!(calib.angle.baseline_mm >= kMinBaselineMm))
    return {"angle_model.L_mm", "is " + fmt("%.2f", calib.angle.baseline_mm) + " mm, under " +
                                    fmt("%.0f", kMinBaselineMm) +
                                    " mm (the same images given for left and right?)"};
  if (auto p = check_axis(calib.angle.camera1, "camera1_right", "right"); !p.ok()) return p;
  if (auto p = check_axis(calib.angle.camera2, "camera2_left", "left"); !p.ok()) return p;
  return {};
}

}  // namespace mealassist::stereo
