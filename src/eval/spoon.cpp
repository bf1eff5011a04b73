// The spoon and arm of spoon.hpp, drawn with OpenCV's anti-aliased primitives.
#include "mealassist/eval/spoon.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace mealassist::eval {

namespace {

bool finite(const cv::Point2f& p) { return std::isfinite(p.x) && std::isfinite(p.y); }

// cv's drawing takes integer points; 4 bits of sub-pixel precision keep thin bars smooth.
constexpr int kShift = 4;
cv::Point fixed(const cv::Point2d& p) {
  return {static_cast<int>(std::lround(p.x * (1 << kShift))),
          static_cast<int>(std::lround(p.y * (1 << kShift)))};
}

// A bar from a to b, `width` pixels thick, in `colour`, with a lighter stripe along one side
// (the light on a tube).
void bar(cv::Mat& img, const cv::Point2d& a, const cv::Point2d& b, double width,
         const cv::Scalar& colour) {
  const int w = std::max(1, static_cast<int>(std::lround(width)));
  cv::line(img, fixed(a), fixed(b), colour, w, cv::LINE_AA, kShift);
  const cv::Point2d d = b - a;
  const double len = std::hypot(d.x, d.y);
  if (len < 1e-6 || width < 4) return;
  const cv::Point2d n{-d.y / len * width * 0.22, d.x / len * width * 0.22};
  const cv::Scalar light = colour * 0.5 + cv::Scalar(128, 128, 128);
  cv::line(img, fixed(a + n), fixed(b + n), light, std::max(1, w / 5), cv::LINE_AA, kShift);
}

}  // namespace

bool draw_spoon(cv::Mat& bgr, const SpoonFace& face, std::mt19937& rng) {
  if (bgr.empty() || bgr.type() != CV_8UC3) return false;
  if (!finite(face.mouth_left) || !finite(face.mouth_right) || !finite(face.mouth_centre) ||
      !finite(face.eyes_centre))
    return false;
  const cv::Point2d left(face.mouth_left), right(face.mouth_right);
  const cv::Point2d c(face.mouth_centre), e(face.eyes_centre);
  const double w = std::hypot(right.x - left.x, right.y - left.y);
  const double de = std::hypot(c.x - e.x, c.y - e.y);
  if (!(w >= 4.0) || !(de > 1.0)) return false;
  std::uniform_real_distribution<double> U(0.0, 1.0);
  auto in = [&](double lo, double hi) { return lo + (hi - lo) * U(rng); };
  const cv::Point2d down = (c - e) * (1.0 / de);  // eyes to mouth
  const cv::Point2d across{-down.y, down.x};      // along the mouth
  const double side = U(rng) < 0.5 ? -1.0 : 1.0;
  // A direction `deg` degrees below the line along the mouth (towards `side`); 90 is down.
  auto away = [&](double deg) {
    const double a = deg * CV_PI / 180.0;
    return across * (side * std::cos(a)) + down * std::sin(a);
  };
  // The handle leaves the bowl sideways (from 25 deg up to 55 deg down) or downwards.
  const double handle_deg = U(rng) < 0.7 ? in(-25.0, 55.0) : in(55.0, 90.0);
  const cv::Point2d out = away(handle_deg);
  const double bowl_len = w * in(0.7, 1.1), bowl_wid = bowl_len * in(0.5, 0.7);
  // The bowl's reach towards the mouth (its ellipse's extent along `down`), so that its top
  // edge lies 0.1 to 0.6 mouth widths under the mouth's centre.
  const double along = out.x * down.x + out.y * down.y;
  const double reach =
      std::hypot(bowl_len / 2 * along, bowl_wid / 2 * std::sqrt(1 - along * along));
  const cv::Point2d bowl = c + down * (reach + w * in(0.1, 0.6)) + across * (w * in(-0.4, 0.4));
  const cv::Point2d handle_end = bowl + out * (bowl_len + w * in(0.6, 1.6));
  const cv::Point2d arm_dir = away(std::clamp(handle_deg + in(-20.0, 35.0), -30.0, 100.0));
  const cv::Point2d arm_end = handle_end + arm_dir * (w * in(2.5, 5.0));
  const double arm_width = w * in(0.3, 0.65);

  const bool grey_arm = U(rng) < 0.6;
  const double g = in(35, 190);
  const cv::Scalar arm_colour = grey_arm ? cv::Scalar(g, g, g * in(0.9, 1.1))
                                         : cv::Scalar(in(0, 255), in(0, 255), in(0, 255));
  const double m = in(120, 235);
  const cv::Scalar metal(m * in(0.92, 1.0), m * in(0.95, 1.0), m * in(0.95, 1.05));

  bar(bgr, handle_end, arm_end, arm_width, arm_colour);
  cv::circle(bgr, fixed(handle_end),
             std::max(1, static_cast<int>(std::lround(arm_width * 0.6))) << kShift,
             arm_colour * 0.85, cv::FILLED, cv::LINE_AA, kShift);
  bar(bgr, bowl, handle_end, w * in(0.07, 0.16), metal);
  const double angle = std::atan2(out.y, out.x) * 180.0 / CV_PI;
  const cv::Size axes(static_cast<int>(std::lround(bowl_len / 2 * (1 << kShift))),
                      static_cast<int>(std::lround(bowl_wid / 2 * (1 << kShift))));
  cv::ellipse(bgr, fixed(bowl), axes, angle, 0, 360, metal, cv::FILLED, cv::LINE_AA, kShift);
  // The bowl's rim, a shade darker, and a highlight.
  cv::ellipse(bgr, fixed(bowl), axes, angle, 0, 360, metal * 0.75, 1, cv::LINE_AA, kShift);
  const cv::Point2d spot = bowl + cv::Point2d(-out.y, out.x) * (bowl_wid * 0.18);
  cv::ellipse(bgr, fixed(spot), cv::Size(axes.width / 3, std::max(1, axes.height / 5)), angle, 0,
              360, metal * 0.4 + cv::Scalar(150, 150, 150), cv::FILLED, cv::LINE_AA, kShift);
  return true;
}

std::uint32_t spoon_seed(const std::string& name) noexcept {
  std::uint32_t h = 2166136261u;
  for (unsigned char ch : name) {
    h ^= ch;
    h *= 16777619u;
  }
  return h;
}

}  // namespace mealassist::eval
