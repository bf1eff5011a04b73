#include "mealassist/control/observer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "mealassist/common/error.hpp"
#include "mealassist/vision/align.hpp"

namespace mealassist::control {

namespace {
constexpr double kRadToDeg = 57.29577951308232;

stereo::PixelPoint px(const vision::PointF& p) { return {p.x, p.y}; }

void check_range(const char* key, double v, double lo, double hi, const char* unit) {
  if (!(v >= lo && v <= hi)) {
    throw ConfigError(std::string("perception.") + key + " = " + std::to_string(v) +
                      ": must be in " + std::to_string(lo) + ".." + std::to_string(hi) + " " +
                      unit);
  }
}

// Exponential smoothing weight for a step of dt with time constant tau.
double blend(double dt, double tau) { return tau <= 0.0 ? 1.0 : 1.0 - std::exp(-dt / tau); }

int grey(const vision::RgbView& v, int x, int y) {
  const std::uint8_t* p = v.row(y) + 3 * x;
  return p[0] + p[1] + p[2];
}

bool box_inside(const vision::RgbView& v, int x0, int y0, int x1, int y1) {
  return x0 >= 0 && y0 >= 0 && x1 < v.width && y1 < v.height;
}

// Vertex offset of the parabola through (-1, a), (0, b), (1, c), in -0.5..0.5.
double parabola_peak(double a, double b, double c) {
  const double d = a - 2.0 * b + c;
  if (!(d < 0.0)) return 0.0;
  return std::clamp(0.5 * (a - c) / d, -0.5, 0.5);
}

constexpr int kMaxSearch = 64;
constexpr int kMaxHalf = 128;
}  // namespace

PatchMatch match_patch(const vision::RgbView& L, vision::PointF left, const vision::RgbView& R,
                       vision::PointF guess, const PatchSearch& ps) {
  PatchMatch out;
  const int half_w = ps.half_w, half_h = ps.half_h, search_x = ps.search_x, search_y = ps.search_y;
  const int step = ps.step;
  if (!L.valid() || !R.valid() || half_w < 2 || half_h < 2 || step < 1 || search_x < 1 || search_y < 1 ||
      search_x > kMaxSearch || search_y > kMaxSearch || half_w > kMaxHalf)
    return out;
  const int lx = static_cast<int>(std::lround(left.x)), ly = static_cast<int>(std::lround(left.y));
  const int gx = static_cast<int>(std::lround(guess.x)), gy = static_cast<int>(std::lround(guess.y));
  if (!box_inside(L, lx - half_w, ly - half_h, lx + half_w, ly + half_h)) return out;
  if (!box_inside(R, gx - half_w - search_x, gy - half_h - search_y, gx + half_w + search_x, gy + half_h + search_y))
    return out;
  // Column weights: a Gaussian across the patch (sigma_x_px > 0) so that the patch's far sides,
  // which lie at other depths on a curved face, count less; 1 everywhere otherwise.
  std::array<double, 2 * kMaxHalf + 1> wcol{};
  for (int dx = -half_w; dx <= half_w; ++dx)
    wcol[static_cast<std::size_t>(dx + half_w)] =
        ps.sigma_x_px > 0 ? std::exp(-0.5 * dx * dx / (ps.sigma_x_px * ps.sigma_x_px)) : 1.0;
  // The template's weighted mean and spread.
  double n = 0, sum = 0, sum2 = 0;
  for (int dy = -half_h; dy <= half_h; dy += step)
    for (int dx = -half_w; dx <= half_w; dx += step) {
      const double wt = wcol[static_cast<std::size_t>(dx + half_w)], g = grey(L, lx + dx, ly + dy);
      n += wt;
      sum += wt * g;
      sum2 += wt * g * g;
    }
  const double t_mean = sum / n, t_var = sum2 - sum * t_mean;
  if (t_var <= n) return out;  // a flat patch matches anywhere
  std::array<double, (2 * kMaxSearch + 1) * (2 * kMaxSearch + 1)> scores{};
  const int w = 2 * search_x + 1;
  double best = -2.0;
  int bi = 0, bj = 0;
  for (int j = -search_y; j <= search_y; ++j)
    for (int i = -search_x; i <= search_x; ++i) {
      double s = 0, s2 = 0, cross = 0;
      for (int dy = -half_h; dy <= half_h; dy += step)
        for (int dx = -half_w; dx <= half_w; dx += step) {
          const double wt = wcol[static_cast<std::size_t>(dx + half_w)];
          const double g = grey(R, gx + i + dx, gy + j + dy);
          s += wt * g;
          s2 += wt * g * g;
          cross += wt * g * (grey(L, lx + dx, ly + dy) - t_mean);
        }
      const double var = s2 - s * s / n;
      const double z = var > 0 ? cross / std::sqrt(var * t_var) : -1.0;
      scores[static_cast<std::size_t>((j + search_y) * w + (i + search_x))] = z;
      if (z > best) {
        best = z;
        bi = i;
        bj = j;
      }
    }
  auto at = [&](int i, int j) { return scores[static_cast<std::size_t>((j + search_y) * w + (i + search_x))]; };
  // On the search border the true peak may lie outside: not a match.
  if (bi == -search_x || bi == search_x || bj == -search_y || bj == search_y) return out;
  const double fx = parabola_peak(at(bi - 1, bj), best, at(bi + 1, bj));
  const double fy = parabola_peak(at(bi, bj - 1), best, at(bi, bj + 1));
  out.ok = true;
  out.score = best;
  out.right = {gx + bi + fx + (left.x - lx), gy + bj + fy + (left.y - ly)};
  return out;
}

void ObserverConfig::validate() const {
  check_range("max_epipolar_px", max_epipolar_px, 0.5, 50.0, "px");
  check_range("max_epipolar_unrefined_px", max_epipolar_unrefined_px, 0.5, 50.0, "px");
  check_range("min_depth_mm", min_depth_mm, 50.0, 5000.0, "mm");
  check_range("max_depth_mm", max_depth_mm, 50.0, 5000.0, "mm");
  if (!(min_depth_mm < max_depth_mm))
    throw ConfigError("perception.min_depth_mm must be below perception.max_depth_mm");
  check_range("position_tau_s", position_tau_s, 0.0, 2.0, "s");
  check_range("opening_tau_s", opening_tau_s, 0.0, 2.0, "s");
  check_range("jump_reset_mm", jump_reset_mm, 5.0, 1000.0, "mm");
  check_range("head_down_pitch_deg", head_down_pitch_deg, 10.0, 80.0, "deg");
  check_range("min_match_score", min_match_score, 0.0, 1.0, "");
  check_range("match_sigma_frac", match_sigma_frac, 0.0, 2.0, "");
}

std::string_view to_string(PairVerdict v) {
  switch (v) {
    case PairVerdict::ok: return "ok";
    case PairVerdict::no_face_left: return "no_face_left";
    case PairVerdict::no_face_right: return "no_face_right";
    case PairVerdict::epipolar_mismatch: return "epipolar_mismatch";
    case PairVerdict::no_match: return "no_match";
    case PairVerdict::unrefined: return "unrefined";
    case PairVerdict::implausible_depth: return "implausible_depth";
    case PairVerdict::no_triangulation: return "no_triangulation";
    case PairVerdict::head_down: return "head_down";
  }
  return "?";
}

ViewFeatures features_of(const vision::DetectionResult& r) {
  ViewFeatures f;
  f.face = r.face_found && (r.shape_found || r.nostrils_found);
  f.head_down = r.head_down;
  if (!f.face) return f;
  if (r.shape_found) {
    const vision::ShapePoints d = vision::derive(r.shape);
    f.mouth = d.mouth;
    f.nostrils = d.nostril_mid;
    f.eyes = {(d.eye_left.x + d.eye_right.x) / 2.0, (d.eye_left.y + d.eye_right.y) / 2.0};
    f.opening = d.gap_ratio;
    f.mouth_width_px = std::hypot(r.shape[54].x - r.shape[48].x, r.shape[54].y - r.shape[48].y);
  } else {  // the blob pipeline (thesis preset): no eye points, no lip gap
    f.mouth = r.mouth_found ? r.mouth_centre : r.nostril_centre;
    f.nostrils = r.nostril_centre;
    f.eyes = r.eyes_found ? vision::PointF{(r.eye_left.x + r.eye_right.x) / 2.0,
                                           (r.eye_left.y + r.eye_right.y) / 2.0}
                          : r.nostril_centre;
    f.opening = r.mouth_found ? (r.mouth_open ? 1.0 : 0.0) : std::nan("");
    if (!r.mouth_found) f.face = r.nostrils_found;
  }
  return f;
}

Observer::Observer(const ObserverConfig& config) : config_(config) { config_.validate(); }

void Observer::reset() {
  have_position_ = false;
  have_opening_ = false;
}

PairObservation Observer::update(double t_s, const ViewFeatures& left, const ViewFeatures& right,
                                 const stereo::StereoModel& model) {
  PairObservation out;
  out.obs.t_s = t_s;
  out.obs.opening = std::nan("");
  if (!left.face || !right.face) {
    out.verdict = left.face ? PairVerdict::no_face_right : PairVerdict::no_face_left;
    return out;
  }
  // The mouth pair(s) to triangulate: the detectors' own points, or each view's mouth matched
  // into the other view (both directions, so neither detector's bias dominates).
  std::array<std::pair<vision::PointF, vision::PointF>, 2> pairs{};
  int n_pairs = 0;
  if (config_.refine_match && left.image && right.image && left.mouth_width_px > 8.0 &&
      right.mouth_width_px > 8.0) {
    double best_score = -1.0;
    for (int dir = 0; dir < 2; ++dir) {
      const ViewFeatures& a = dir == 0 ? left : right;
      const ViewFeatures& b = dir == 0 ? right : left;
      // a's mouth patch (1.2 x 0.5 mouth widths), searched in b around b's column and a's row
      // (the cameras sit side by side: the epipolar line runs close to that row), +-0.3 mouth
      // widths along it and +-8 px across.
      const double mw = a.mouth_width_px;
      const int half_w = static_cast<int>(0.6 * mw), half_h = std::max(3, static_cast<int>(0.25 * mw));
      const int sx = std::clamp(static_cast<int>(0.3 * mw), 4, kMaxSearch), sy = 8;
      const int step = std::max(1, static_cast<int>(mw / 24.0));
      PatchSearch ps;
      ps.half_w = half_w;
      ps.half_h = half_h;
      ps.search_x = sx;
      ps.search_y = sy;
      ps.step = step;
      ps.sigma_x_px = config_.match_sigma_frac * mw;
      const PatchMatch pm = match_patch(*a.image, a.mouth, *b.image, {b.mouth.x, a.mouth.y}, ps);
      best_score = std::max(best_score, pm.score);
      if (!pm.ok || pm.score < config_.min_match_score) continue;
      pairs[static_cast<std::size_t>(n_pairs++)] = dir == 0 ? std::pair{a.mouth, pm.right} : std::pair{pm.right, a.mouth};
      out.match_shift_px = std::max(out.match_shift_px, std::hypot(pm.right.x - b.mouth.x, pm.right.y - b.mouth.y));
    }
    out.match_score = best_score;
    out.refined = n_pairs > 0;
  }
  if (n_pairs == 0) {  // no refinement (or no match, e.g. the spoon covers the mouth): the detectors' points
    pairs[0] = {left.mouth, right.mouth};
    n_pairs = 1;
  }
  stereo::Point3Mm p{0, 0, 0};
  for (int k = 0; k < n_pairs; ++k) {
    const auto& [l, r] = pairs[static_cast<std::size_t>(k)];
    const stereo::StereoMeasurement m = model.triangulate(px(l), px(r));
    out.epipolar_px = std::max(out.epipolar_px, m.epipolar_px);
    if (!m.ok()) {
      out.verdict = PairVerdict::no_triangulation;
      return out;
    }
    if (m.epipolar_px > (out.refined ? config_.max_epipolar_px : config_.max_epipolar_unrefined_px)) {
      out.verdict = PairVerdict::epipolar_mismatch;
      return out;
    }
    p.x_mm += m.point_rig_mm.x_mm / n_pairs;
    p.y_mm += m.point_rig_mm.y_mm / n_pairs;
    p.z_mm += m.point_rig_mm.z_mm / n_pairs;
  }
  if (p.z_mm < config_.min_depth_mm || p.z_mm > config_.max_depth_mm) {
    out.verdict = PairVerdict::implausible_depth;
    return out;
  }
  out.mouth_raw_mm = p;
  out.obs.face = true;
  // Head pitch from the 3D eyes -> mouth vector: upright it points down (-Y); a dropped head
  // turns it back, away from the cameras (+Z).
  const stereo::StereoMeasurement e = model.triangulate(px(left.eyes), px(right.eyes));
  if (e.ok()) {
    const double dy = p.y_mm - e.point_rig_mm.y_mm, dz = p.z_mm - e.point_rig_mm.z_mm;
    out.pitch_deg = std::atan2(dz, -dy) * kRadToDeg;
  }
  out.obs.head_down = left.head_down || right.head_down ||
                      out.pitch_deg > config_.head_down_pitch_deg;
  out.verdict = out.obs.head_down ? PairVerdict::head_down : out.refined || !config_.refine_match ? PairVerdict::ok : PairVerdict::unrefined;

  // Temporal filter of the mouth point (restarted on a jump). A pair measured from the
  // detectors' points alone while the patch match failed (the spoon covering the mouth, most
  // often) says the face is there, but its depth is not trusted: the position holds.
  const bool trusted = out.refined || !config_.refine_match;
  if (trusted) {
    const double dt = std::max(0.0, t_s - last_t_s_);
    const double jump = have_position_ ? std::hypot(p.x_mm - position_.x_mm, p.y_mm - position_.y_mm,
                                                    p.z_mm - position_.z_mm)
                                       : 0.0;
    if (!have_position_ || jump > config_.jump_reset_mm) {
      position_ = p;
    } else {
      const double a = blend(dt, config_.position_tau_s);
      position_.x_mm += a * (p.x_mm - position_.x_mm);
      position_.y_mm += a * (p.y_mm - position_.y_mm);
      position_.z_mm += a * (p.z_mm - position_.z_mm);
    }
    have_position_ = true;
    last_t_s_ = t_s;
  }
  out.obs.mouth_valid = have_position_;
  out.obs.mouth_cam_mm = {position_.x_mm, position_.y_mm, position_.z_mm};

  const double raw = (std::isfinite(left.opening) && std::isfinite(right.opening))
                         ? 0.5 * (left.opening + right.opening)
                         : std::nan("");
  out.opening_raw = raw;
  if (std::isfinite(raw)) {
    const double a = have_opening_ ? blend(t_s - last_opening_t_s_, config_.opening_tau_s) : 1.0;
    opening_ += a * (raw - opening_);
    have_opening_ = true;
    last_opening_t_s_ = t_s;
    out.obs.opening = opening_;
  }
  return out;
}

}  // namespace mealassist::control
