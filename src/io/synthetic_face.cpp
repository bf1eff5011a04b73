// The drawn face: OpenCV drawing in face-local coordinates (u right, v down, origin at the
// face centre), turned by the tilt and foreshortened by the pitch.
#include "mealassist/io/synthetic_face.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <string>

#include "mealassist/common/error.hpp"

namespace mealassist::io {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kShift = 4;  // sub-pixel drawing: coordinates in 1/16 px
constexpr double kOne = 1 << kShift;

cv::Scalar lit(Rgb8 c, double k) {
  auto ch = [k](std::uint8_t v) { return std::min(255.0, std::round(v * k)); };
  return cv::Scalar(ch(c.b), ch(c.g), ch(c.r));
}

struct Frame {
  double cx, cy, ca, sa;          // centre, cos / sin of tilt
  double W, H;                    // face ellipse full width / height
  double pitch_cos, pitch_shift;  // v' = v * pitch_cos + pitch_shift (in H units)
  cv::Point2d to_image(double u_w, double v_h) const {  // u in W units, v in H units
    const double u = u_w * W, v = (v_h * pitch_cos + pitch_shift) * H;
    return {cx + u * ca - v * sa, cy + u * sa + v * ca};
  }
};

void ellipse(cv::Mat& img, const Frame& f, double u_w, double v_h, double au_w, double av_h,
             const cv::Scalar& colour, double extra_angle_deg = 0.0, double start = 0,
             double end = 360) {
  const cv::Point2d c = f.to_image(u_w, v_h);
  const double au = std::max(0.5, au_w * f.W), av = std::max(0.0, av_h * f.H * f.pitch_cos);
  if (av < 0.25) return;
  const double angle = std::atan2(f.sa, f.ca) * 180.0 / kPi + extra_angle_deg;
  cv::ellipse(
      img,
      cv::Point(static_cast<int>(std::lround(c.x * kOne)),
                static_cast<int>(std::lround(c.y * kOne))),
      cv::Size(static_cast<int>(std::lround(au * kOne)), static_cast<int>(std::lround(av * kOne))),
      angle, start, end, colour, cv::FILLED, cv::LINE_AA, kShift);
}

void check(bool ok, const char* what) {
  if (!ok) throw ConfigError(std::string("synthetic face: ") + what);
}

}  // namespace

SyntheticFaceTruth draw_synthetic_face(cv::Mat& canvas, const SyntheticFaceParams& p) {
  if (canvas.empty() || canvas.type() != CV_8UC3)
    throw IoError("synthetic face: the canvas must be a non-empty 8-bit 3-channel image");
  check(std::isfinite(p.centre_x_px) && std::isfinite(p.centre_y_px), "centre must be finite");
  check(std::isfinite(p.face_width_px) && p.face_width_px > 0.0, "face_width_px must be positive");
  check(std::isfinite(p.tilt_deg) && std::abs(p.tilt_deg) <= 180.0,
        "tilt_deg must be in -180..180");
  check(std::isfinite(p.pitch_deg) && std::abs(p.pitch_deg) < 80.0,
        "pitch_deg must be in (-80, 80)");
  check(std::isfinite(p.mouth_open) && p.mouth_open >= 0.0 && p.mouth_open <= 1.0,
        "mouth_open must be in 0..1");
  check(std::isfinite(p.brightness) && p.brightness > 0.0, "brightness must be positive");

  const double tilt = p.tilt_deg * kPi / 180.0, pitch = p.pitch_deg * kPi / 180.0;
  const Frame f{p.centre_x_px,   p.centre_y_px,         std::cos(tilt),  std::sin(tilt),
                p.face_width_px, 1.3 * p.face_width_px, std::cos(pitch), 0.35 * std::sin(pitch)};
  const double k = p.brightness;

  // Face ellipse (not foreshortened: the head's outline barely changes with pitch).
  {
    const double a = f.W / 2.0, b = f.H / 2.0;
    cv::ellipse(
        canvas,
        cv::Point(static_cast<int>(std::lround(f.cx * kOne)),
                  static_cast<int>(std::lround(f.cy * kOne))),
        cv::Size(static_cast<int>(std::lround(a * kOne)), static_cast<int>(std::lround(b * kOne))),
        p.tilt_deg, 0, 360, lit(p.skin, k), cv::FILLED, cv::LINE_AA, kShift);
  }
  if (p.draw_hair) {
    const Frame top{f.cx, f.cy, f.ca, f.sa, f.W, f.H, 1.0, 0.0};
    ellipse(canvas, top, 0.0, -0.25, 0.53, 0.30, lit({40, 30, 25}, k), 0.0, 180, 360);
  }
  SyntheticFaceTruth t;
  if (p.draw_eyes) {
    for (double side : {-1.0, 1.0}) {
      ellipse(canvas, f, side * 0.2, -0.17, 0.10, 0.018, lit({60, 40, 30}, k));      // brow
      ellipse(canvas, f, side * 0.2, -0.09, 0.085, 0.035, lit({220, 220, 215}, k));  // sclera
      ellipse(canvas, f, side * 0.2, -0.09, 0.03, 0.03 * f.W / f.H, lit({50, 35, 30}, k));  // iris
    }
  }
  t.eye_left = f.to_image(-0.2, -0.09);
  t.eye_right = f.to_image(0.2, -0.09);

  // Nostrils.
  for (double side : {-1.0, 1.0})
    ellipse(canvas, f, side * 0.075, 0.12, 0.03, 0.02, lit(p.nostril, k));
  t.nostril_left = f.to_image(-0.075, 0.12);
  t.nostril_right = f.to_image(0.075, 0.12);
  t.nostril_centre = (t.nostril_left + t.nostril_right) * 0.5;

  // Mouth: lips around a dark interior whose height grows with mouth_open.
  const double open = p.mouth_open;
  ellipse(canvas, f, 0.0, 0.27, 0.18, 0.035 + 0.06 * open, lit(p.lips, k));
  if (open > 0.0) {
    const double iu = 0.15 * (0.8 + 0.2 * open), iv = 0.055 * open;
    ellipse(canvas, f, 0.0, 0.27, iu, iv, lit(p.mouth_inside, k));
    t.mouth_inside_area_px = kPi * iu * f.W * iv * f.H * f.pitch_cos;
    t.opening_ratio = (2.0 * iv * f.H * f.pitch_cos) / (2.0 * 0.18 * f.W);
  } else {
    // Closed: a thin dark line between the lips.
    ellipse(canvas, f, 0.0, 0.27, 0.16, std::max(0.6, 0.005 * f.W) / f.H, lit({70, 30, 30}, k));
  }
  t.mouth_centre = f.to_image(0.0, 0.27);
  t.mouth_open = open >= kSyntheticMouthOpenFrom;

  const double a = f.W / 2.0, b = f.H / 2.0;
  const double hx = std::sqrt(a * a * f.ca * f.ca + b * b * f.sa * f.sa);
  const double hy = std::sqrt(a * a * f.sa * f.sa + b * b * f.ca * f.ca);
  t.face_box = cv::Rect2d(f.cx - hx, f.cy - hy, 2 * hx, 2 * hy);
  return t;
}

SyntheticFace render_synthetic_face(const SyntheticFaceParams& params, cv::Size size,
                                    Rgb8 background) {
  if (size.width <= 0 || size.height <= 0)
    throw ConfigError("synthetic face: image size must be positive");
  SyntheticFace out;
  out.bgr = cv::Mat(
      size, CV_8UC3,
      lit(background,
          std::isfinite(params.brightness) && params.brightness > 0 ? params.brightness : 1.0));
  out.truth = draw_synthetic_face(out.bgr, params);
  return out;
}

}  // namespace mealassist::io
