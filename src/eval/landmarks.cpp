#include "mealassist/eval/landmarks.hpp"

#include <cmath>
#include <numbers>

namespace mealassist::eval {

namespace {

cv::Point2f mean_of(const Landmarks68& p, int first, int last) {
  cv::Point2d s(0, 0);
  for (int i = first; i <= last; ++i) s += cv::Point2d(p[i]);
  const double n = last - first + 1;
  return {static_cast<float>(s.x / n), static_cast<float>(s.y / n)};
}

double dist(cv::Point2f a, cv::Point2f b) { return std::hypot(double(a.x - b.x), double(a.y - b.y)); }

}  // namespace

FacePoints derive_points(const Landmarks68& p) {
  FacePoints f;
  f.nostril_left = (p[31] + p[32]) * 0.5f;
  f.nostril_right = (p[34] + p[35]) * 0.5f;
  f.nostril_mid = mean_of(p, 31, 35);
  f.mouth_centre = mean_of(p, 48, 67);
  const double width = dist(p[48], p[54]);
  const double gap = (dist(p[61], p[67]) + dist(p[62], p[66]) + dist(p[63], p[65])) / 3.0;
  f.mouth_open_ratio = width > 0 ? gap / width : 0.0;
  f.iod_px = dist(p[36], p[45]);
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
  const cv::Point2d e0(p[36]), e1(p[45]), nose(p[30]);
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
