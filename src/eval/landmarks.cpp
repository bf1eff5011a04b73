#include "mealassist/eval/landmarks.hpp"

#include <cmath>
#include <numbers>

#include "mealassist/vision/align.hpp"
#include "mealassist/vision/landmarks68.hpp"

namespace mealassist::eval {

namespace {

double dist(cv::Point2f a, cv::Point2f b) {
  return std::hypot(double(a.x - b.x), double(a.y - b.y));
}

}  // namespace

FacePoints derive_points(const Landmarks68& p) {
  // The detector's own derivation (vision::derive), so the truth and the detector's features
  // cannot drift apart; the points keep their coordinates (no pixel-convention shift).
  vision::Shape68 s;
  for (std::size_t k = 0; k < s.size(); ++k) s[k] = {p[k].x, p[k].y};
  const vision::ShapePoints d = vision::derive(s);
  auto f2 = [](const vision::PointF& q) {
    return cv::Point2f(static_cast<float>(q.x), static_cast<float>(q.y));
  };
  FacePoints f;
  f.nostril_left = f2(d.nostril_left);
  f.nostril_right = f2(d.nostril_right);
  f.nostril_mid = f2(d.nostril_mid);
  f.mouth_centre = f2(d.mouth);
  f.mouth_open_ratio = d.gap_ratio;
  f.iod_px = dist(p[vision::lm::kEyeLeftOuter], p[vision::lm::kEyeRightOuter]);
  return f;
}

cv::Rect2f landmark_box(const Landmarks68& p) {
  float x0 = p[0].x, x1 = p[0].x, y0 = p[0].y, y1 = p[0].y;
  for (const auto& q : p) {
    x0 = std::min(x0, q.x);
    x1 = std::max(x1, q.x);
    y0 = std::min(y0, q.y);
    y1 = std::max(y1, q.y);
  }
  return {x0, y0, x1 - x0, y1 - y0};
}

HeadPose head_pose(const Landmarks68& p) {
  HeadPose h;
  const cv::Point2d e0(p[vision::lm::kEyeLeftOuter]), e1(p[vision::lm::kEyeRightOuter]),
      nose(p[vision::lm::kNoseTip]);
  const cv::Point2d eye = e1 - e0;
  const double eye_len2 = eye.dot(eye);
  if (eye_len2 > 0) h.yaw_index = 2.0 * (nose - e0).dot(eye) / eye_len2 - 1.0;
  const cv::Point2d eye_mid = (e0 + e1) * 0.5;
  const FacePoints f = derive_points(p);
  const cv::Point2d axis = cv::Point2d(f.mouth_centre) - eye_mid;
  const double axis_len2 = axis.dot(axis);
  if (axis_len2 > 0) h.pitch_index = (nose - eye_mid).dot(axis) / axis_len2;
  h.roll_deg = std::atan2(eye.y, eye.x) * 180.0 / std::numbers::pi;
  return h;
}

std::string_view yaw_bin(double y) {
  const double a = std::abs(y);
  return a < 0.2 ? "yaw frontal" : a < 0.5 ? "yaw turned" : "yaw strong";
}
std::string_view pitch_bin(double p) {
  return p < 0.42 ? "pitch up" : p <= 0.58 ? "pitch level" : "pitch down";
}
std::string_view roll_bin(double r) {
  const double a = std::abs(r);
  return a < 10 ? "roll level" : a < 25 ? "roll tilted" : "roll strong";
}

}  // namespace mealassist::eval
