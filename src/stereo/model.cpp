#include "mealassist/stereo/model.hpp"

#include <algorithm>
#include <cmath>

#include "mat3.hpp"

namespace mealassist::stereo {

using namespace detail;

const char* to_string(TriangulationStatus s) {
  switch (s) {
    case TriangulationStatus::kOk:
      return "ok";
    case TriangulationStatus::kInvalidInput:
      return "invalid input (NaN or infinite pixel)";
    case TriangulationStatus::kOutsideImage:
      return "pixel outside the image";
    case TriangulationStatus::kNonPositiveDisparity:
      return "zero or negative disparity";
    case TriangulationStatus::kBehindCamera:
      return "behind the cameras";
  }
  return "unknown";
}

const char* to_string(ModelKind k) {
  switch (k) {
    case ModelKind::kPinhole:
      return "pinhole";
    case ModelKind::kAngle:
      return "angle";
    case ModelKind::kAngleThesis:
      return "angle-uncorrected";
  }
  return "unknown";
}

std::optional<ModelKind> model_kind_from_string(std::string_view name) {
  for (ModelKind k : {ModelKind::kPinhole, ModelKind::kAngle, ModelKind::kAngleThesis})
    if (name == to_string(k)) return k;
  return std::nullopt;
}

namespace {

constexpr double kMaxRangeMm = 1e7;  // beyond 10 km the disparity is numerically zero

StereoMeasurement fail(TriangulationStatus s) {
  StereoMeasurement m;
  m.status = s;
  return m;
}

bool finite(PixelPoint p) { return std::isfinite(p.x_px) && std::isfinite(p.y_px); }

double dist(PixelPoint a, PixelPoint b) { return std::hypot(a.x_px - b.x_px, a.y_px - b.y_px); }

// Angle between ray d2 and the plane through the baseline and ray d1, as pixels of focal f.
double epipolar_px(const V3& baseline, const V3& d1, const V3& d2, double f) {
  const V3 n = cross(baseline, d1);
  const double nn = norm(n) * norm(d2);
  if (!(nn > 0)) return 0.0;
  return std::abs(dot(n, d2)) / nn * f;
}

// Finishes a measurement: residuals from the forward model, checks the point is in front.
StereoMeasurement finish(const StereoModel& model, const V3& p, PixelPoint left, PixelPoint right,
                         double epi) {
  if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
    return fail(TriangulationStatus::kNonPositiveDisparity);
  const StereoProjection proj = model.project({p[0], p[1], p[2]});
  if (!proj.visible) return fail(TriangulationStatus::kBehindCamera);
  StereoMeasurement m;
  m.status = TriangulationStatus::kOk;
  m.point_rig_mm = {p[0], p[1], p[2]};
  const double r = std::max(dist(proj.left, left), dist(proj.right, right));
  m.reprojection_px = std::isfinite(r) ? r : 0.0;
  m.epipolar_px = std::isfinite(epi) ? epi : 0.0;
  return m;
}

}  // namespace

// ---------------------------------------------------------------- pinhole

PinholeStereoModel::PinholeStereoModel(const StereoCalibration& calib)
    : left_(calib.left), right_(calib.right) {
  const RigFrame f = rig_frame(calib);
  R_rig_left_ = f.R_rig_from_left;
  R_rig_right_ = mul(f.R_rig_from_left, transpose(calib.R));
  c_left_ = mul(f.R_rig_from_left, scale(f.origin_left_mm, -1.0));
  const V3 c_right_in_left = scale(mul_t(calib.R, calib.T_mm), -1.0);
  c_right_ = mul(f.R_rig_from_left, sub(c_right_in_left, f.origin_left_mm));
}

StereoMeasurement PinholeStereoModel::triangulate(PixelPoint left, PixelPoint right) const {
  if (!finite(left) || !finite(right)) return fail(TriangulationStatus::kInvalidInput);
  if (!inside_image(left_, left) || !inside_image(right_, right))
    return fail(TriangulationStatus::kOutsideImage);
  NormalizedPoint nl, nr;
  if (!pixel_to_normalized(left_, left, nl) || !pixel_to_normalized(right_, right, nr))
    return fail(TriangulationStatus::kOutsideImage);
  const V3 dl = mul(R_rig_left_, V3{nl.x, nl.y, 1.0});
  const V3 dr = mul(R_rig_right_, V3{nr.x, nr.y, 1.0});
  // Midpoint of the closest approach of cL + s dl and cR + t dr.
  const V3 w0 = sub(c_left_, c_right_);
  const double a = dot(dl, dl), b = dot(dl, dr), c = dot(dr, dr), d = dot(dl, w0), e = dot(dr, w0);
  const double den = a * c - b * b;
  if (!(den > 1e-14 * a * c)) return fail(TriangulationStatus::kNonPositiveDisparity);
  const double s = (b * e - c * d) / den, t = (a * e - b * d) / den;
  if (!(s > 0) || !(t > 0)) return fail(TriangulationStatus::kNonPositiveDisparity);
  const V3 p = scale(add(add(c_left_, scale(dl, s)), add(c_right_, scale(dr, t))), 0.5);
  if (!(norm(p) < kMaxRangeMm)) return fail(TriangulationStatus::kNonPositiveDisparity);
  return finish(*this, p, left, right, epipolar_px(sub(c_right_, c_left_), dl, dr, right_.fy_px));
}

StereoProjection PinholeStereoModel::project(CameraPointMm p) const {
  StereoProjection out;
  const V3 pr{p.x_mm, p.y_mm, p.z_mm};
  const V3 a = mul_t(R_rig_left_, sub(pr, c_left_));
  const V3 b = mul_t(R_rig_right_, sub(pr, c_right_));
  if (!(a[2] > 0) || !(b[2] > 0)) return out;
  out.visible = true;
  out.left = normalized_to_pixel(left_, {a[0] / a[2], a[1] / a[2]});
  out.right = normalized_to_pixel(right_, {b[0] / b[2], b[1] / b[2]});
  return out;
}

// ---------------------------------------------------------------- angle model

AngleStereoModel::AngleStereoModel(const AngleModelParams& params, const StereoCalibration& calib,
                                   AngleModelOptions options)
    : params_(params), options_(options) {
  auto setup = [&](Cam& c, const AngleCameraParams& p, const CameraIntrinsics& lens, double x_mm) {
    c.p = p;
    c.lens = lens;
    c.fx = params.width_px / (2.0 * std::tan(p.alpha_deg * kDeg / 2.0));
    c.fy = params.height_px / (2.0 * std::tan(p.beta_deg * kDeg / 2.0));
    c.R = mul(rot_y((p.theta0_deg - 90.0) * kDeg),
              mul(rot_x((90.0 - p.phi0_deg) * kDeg), mul(rot_z(p.roll_deg * kDeg), kCamToRigAxes)));
    c.cx_rig_mm = x_mm;
  };
  setup(cam1_, params.camera1, calib.right, -params.baseline_mm / 2.0);
  setup(cam2_, params.camera2, calib.left, params.baseline_mm / 2.0);
}

std::string AngleStereoModel::name() const {
  if (options_.correct_distortion && options_.exact_angles) return "angle";
  if (!options_.correct_distortion && !options_.exact_angles) return "angle-uncorrected";
  return std::string("angle(") + (options_.exact_angles ? "exact" : "linear") + "," +
         (options_.correct_distortion ? "corrected" : "uncorrected") + ")";
}

bool AngleStereoModel::ray(const Cam& c, PixelPoint px, std::array<double, 3>& dir) const {
  PixelPoint u = px;
  if (options_.correct_distortion && !undistort_pixel(c.lens, px, u)) return false;
  if (options_.exact_angles) {
    dir = mul(c.R, V3{(u.x_px - c.p.centre_x_px) / c.fx, (u.y_px - c.p.centre_y_px) / c.fy, 1.0});
  } else {  // thesis 2.1, 2.2 (with the image centre as a parameter)
    const double theta =
        (c.p.theta0_deg - (u.x_px - c.p.centre_x_px) * c.p.alpha_deg / params_.width_px) * kDeg;
    const double phi =
        (c.p.phi0_deg + (u.y_px - c.p.centre_y_px) * c.p.beta_deg / params_.height_px) * kDeg;
    dir = {-std::cos(theta) * std::sin(phi), std::cos(phi), std::sin(theta) * std::sin(phi)};
  }
  return true;
}

bool AngleStereoModel::forward(const Cam& c, CameraPointMm p, PixelPoint& px) const {
  const V3 d{p.x_mm - c.cx_rig_mm, p.y_mm, p.z_mm};
  PixelPoint u;
  if (options_.exact_angles) {
    const V3 cc = mul_t(c.R, d);
    if (!(cc[2] > 0)) return false;
    u = {c.p.centre_x_px + c.fx * cc[0] / cc[2], c.p.centre_y_px + c.fy * cc[1] / cc[2]};
  } else {
    if (!(d[2] > 0)) return false;
    const double theta = std::atan2(d[2], -d[0]) / kDeg;
    const double phi = std::atan2(std::hypot(d[0], d[2]), d[1]) / kDeg;
    u = {c.p.centre_x_px + (c.p.theta0_deg - theta) * params_.width_px / c.p.alpha_deg,
         c.p.centre_y_px + (phi - c.p.phi0_deg) * params_.height_px / c.p.beta_deg};
  }
  if (options_.correct_distortion) {
    px = normalized_to_pixel(
        c.lens, {(u.x_px - c.lens.cx_px) / c.lens.fx_px, (u.y_px - c.lens.cy_px) / c.lens.fy_px});
  } else {
    px = u;
  }
  return std::isfinite(px.x_px) && std::isfinite(px.y_px);
}

bool AngleStereoModel::pixel_to_angles(int camera, PixelPoint pixel, double& theta_deg,
                                       double& phi_deg) const {
  V3 d;
  if (!finite(pixel) || !ray(camera == 1 ? cam1_ : cam2_, pixel, d)) return false;
  theta_deg = std::atan2(d[2], -d[0]) / kDeg;
  phi_deg = std::atan2(std::hypot(d[0], d[2]), d[1]) / kDeg;
  return true;
}

StereoMeasurement AngleStereoModel::triangulate(PixelPoint left, PixelPoint right) const {
  if (!finite(left) || !finite(right)) return fail(TriangulationStatus::kInvalidInput);
  if (!inside_image(cam2_.lens, left) || !inside_image(cam1_.lens, right))
    return fail(TriangulationStatus::kOutsideImage);
  V3 d1, d2;  // camera 1 = right, camera 2 = left
  if (!ray(cam1_, right, d1) || !ray(cam2_, left, d2))
    return fail(TriangulationStatus::kOutsideImage);
  // sin(theta) > 0 <=> the ray goes forward (dZ > 0); cot(theta) = -dX / dZ;
  // cot(phi1) / sin(theta1) = dY1 / dZ1.
  if (!(d1[2] > 0) || !(d2[2] > 0)) return fail(TriangulationStatus::kBehindCamera);
  const double cot1 = -d1[0] / d1[2], cot2 = -d2[0] / d2[2];
  const double disparity = cot2 - cot1;  // = (tan1 - tan2) / (tan1 tan2)
  if (!(disparity > 0)) return fail(TriangulationStatus::kNonPositiveDisparity);
  const double L = params_.baseline_mm;
  const double z = L / disparity;  // (2.5)
  if (!(z < kMaxRangeMm)) return fail(TriangulationStatus::kNonPositiveDisparity);
  const double x = -L / 2.0 - z * cot1;  // (2.6)
  const double y = z * d1[1] / d1[2];    // (2.7)
  const V3 baseline{L, 0, 0};
  return finish(*this, {x, y, z}, left, right, epipolar_px(baseline, d1, d2, cam2_.fy));
}

StereoProjection AngleStereoModel::project(CameraPointMm p) const {
  StereoProjection out;
  if (!forward(cam2_, p, out.left) || !forward(cam1_, p, out.right)) return out;
  out.visible = true;
  return out;
}

std::unique_ptr<StereoModel> make_model(ModelKind kind, const StereoCalibration& calib) {
  switch (kind) {
    case ModelKind::kPinhole:
      return std::make_unique<PinholeStereoModel>(calib);
    case ModelKind::kAngle:
      return std::make_unique<AngleStereoModel>(calib.angle, calib);
    case ModelKind::kAngleThesis:
      return std::make_unique<AngleStereoModel>(thesis_linear_params(calib), calib,
                                                AngleModelOptions{false, false});
  }
  return nullptr;
}

}  // namespace mealassist::stereo
