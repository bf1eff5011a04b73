#include "mealassist/eval/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace mealassist::eval {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
double dist(cv::Point2f a, cv::Point2f b) {
  return std::hypot(double(a.x - b.x), double(a.y - b.y));
}
double ratio(int a, int b) { return b > 0 ? static_cast<double>(a) / b : kNaN; }
}  // namespace

bool face_matches(const cv::Rect2f& f, const cv::Rect2f& t) {
  if (f.width <= 0 || f.height <= 0 || t.width <= 0 || t.height <= 0) return false;
  const double cx = f.x + f.width / 2.0, cy = f.y + f.height / 2.0;
  const double mx = 0.1 * t.width, my = 0.1 * t.height;
  const bool inside =
      cx >= t.x - mx && cx <= t.x + t.width + mx && cy >= t.y - my && cy <= t.y + t.height + my;
  const double w = f.width / t.width;
  return inside && w >= 0.4 && w <= 2.5;
}

Score score(const MethodOutput& out, const GroundTruth& truth, bool method_has_open) {
  Score s;
  s.found = out.face.has_value() && face_matches(*out.face, truth.face_box);
  // Points and the open answer count only for the annotated face: points of another face (or
  // of a box somewhere else) are not this face's, and a face not found means "closed".
  if (s.found && truth.points && truth.points->iod_px > 0) {
    const double iod = truth.points->iod_px;
    if (out.nostril_mid)
      s.nostril_err_iod = dist(*out.nostril_mid, truth.points->nostril_mid) / iod;
    if (out.mouth) s.mouth_err_iod = dist(*out.mouth, truth.points->mouth_centre) / iod;
  }
  if (method_has_open) s.open_pred = s.found && out.open.value_or(false);
  if (s.found && out.opening) s.opening_pred = *out.opening;
  return s;
}

void Confusion::add(bool p, bool t) {
  if (p && t)
    ++tp;
  else if (p && !t)
    ++fp;
  else if (!p && t)
    ++fn;
  else
    ++tn;
}
double Confusion::accuracy() const { return ratio(tp + tn, total()); }
double Confusion::precision() const { return ratio(tp, tp + fp); }
double Confusion::recall() const { return ratio(tp, tp + fn); }

double fraction_within(const std::vector<double>& errors, int n_total, double threshold) {
  if (n_total <= 0) return kNaN;
  const auto n =
      std::count_if(errors.begin(), errors.end(), [&](double e) { return e <= threshold; });
  return static_cast<double>(n) / n_total;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const double pos = std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(pos));
  const size_t j = std::min(i + 1, v.size() - 1);
  const double f = pos - static_cast<double>(i);
  return v[i] * (1 - f) + v[j] * f;
}

}  // namespace mealassist::eval
