#include "mealassist/control/observer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "mealassist/common/error.hpp"
#include "mealassist/vision/align.hpp"
#include "mealassist/vision/landmarks68.hpp"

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

bool PixelCapsule::contains(double x, double y) const {
  const double vx = b.x - a.x, vy = b.y - a.y, len2 = vx * vx + vy * vy;
  const double t = len2 > 0 ? std::clamp(((x - a.x) * vx + (y - a.y) * vy) / len2, 0.0, 1.0) : 0.0;
  const double dx = x - (a.x + t * vx), dy = y - (a.y + t * vy);
  return dx * dx + dy * dy <= radius_px * radius_px;
}

namespace {

bool masked(std::span<const PixelCapsule> mask, double x, double y) {
  for (const PixelCapsule& c : mask)
    if (c.contains(x, y)) return true;
  return false;
}

// 1 where a pixel of the box (x0, y0, w, h) may be used, 0 where the mask covers it. The
// buffer is the caller's thread's, sized once.
const std::uint8_t* mask_box(std::span<const PixelCapsule> mask, int x0, int y0, int w, int h,
                             int slot) {
  thread_local std::array<std::vector<std::uint8_t>, 2> buf;
  auto& v = buf[static_cast<std::size_t>(slot)];
  constexpr std::size_t kMaxBox =
      (2 * (kMaxHalf + kMaxSearch) + 1) * (2 * (kMaxHalf + kMaxSearch) + 1);
  if (v.capacity() < kMaxBox) v.reserve(kMaxBox);  // once per thread: no allocation per frame
  v.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 1);
  if (mask.empty()) return v.data();
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (masked(mask, x0 + x, y0 + y)) v[static_cast<std::size_t>(y * w + x)] = 0;
  return v.data();
}

// match_patch's per-call tables, the caller's thread's, sized once (no allocation per frame).
struct PatchBuffers {
  std::vector<int> at;         // template sample -> index in the search box at offset (0, 0)
  std::vector<double> grey;    // its grey value
  std::vector<double> weight;  // its column weight
  std::size_t count = 0;
  std::vector<int> box;  // the search box's grey values, rw x rh
};

const PatchBuffers& patch_buffers(const vision::RgbView& L, const vision::RgbView& R, int lx,
                                  int ly, int rx0, int ry0, int rw, int rh, int half_w, int half_h,
                                  int search_x, int search_y, int step, const std::uint8_t* tmask,
                                  int tw, const std::array<double, 2 * kMaxHalf + 1>& wcol) {
  thread_local PatchBuffers b;
  constexpr auto kBoxSide = static_cast<std::size_t>(2 * (kMaxHalf + kMaxSearch) + 1);
  constexpr auto kTemplateSide = static_cast<std::size_t>(2 * kMaxHalf + 1);
  if (b.box.capacity() < kBoxSide * kBoxSide) {  // once per thread
    b.box.reserve(kBoxSide * kBoxSide);
    b.at.resize(kTemplateSide * kTemplateSide);
    b.grey.resize(kTemplateSide * kTemplateSide);
    b.weight.resize(kTemplateSide * kTemplateSide);
  }
  const auto width = static_cast<std::size_t>(rw);
  b.box.resize(width * static_cast<std::size_t>(rh));
  for (int y = 0; y < rh; ++y) {
    int* row = b.box.data() + static_cast<std::size_t>(y) * width;
    for (int x = 0; x < rw; ++x) {
      row[x] = grey(R, rx0 + x, ry0 + y);
    }
  }
  b.count = 0;
  for (int dy = -half_h; dy <= half_h; dy += step) {
    const std::uint8_t* trow =
        tmask + static_cast<std::size_t>(dy + half_h) * static_cast<std::size_t>(tw);
    for (int dx = -half_w; dx <= half_w; dx += step) {
      if (!trow[dx + half_w]) {
        continue;
      }
      const int col = dx + half_w;
      b.at[b.count] = (dy + half_h + search_y) * rw + col + search_x;
      b.grey[b.count] = grey(L, lx + dx, ly + dy);
      b.weight[b.count] = wcol[static_cast<std::size_t>(col)];
      ++b.count;
    }
  }
  return b;
}

}  // namespace

PatchMatch match_patch(const vision::RgbView& L, vision::PointF left, const vision::RgbView& R,
                       vision::PointF guess, const PatchSearch& ps) {
  PatchMatch out;
  const int half_w = ps.half_w, half_h = ps.half_h, search_x = ps.search_x, search_y = ps.search_y;
  const int step = ps.step;
  if (!L.valid() || !R.valid() || half_w < 2 || half_h < 2 || step < 1 || search_x < 1 ||
      search_y < 1 || search_x > kMaxSearch || search_y > kMaxSearch || half_w > kMaxHalf ||
      half_h > kMaxHalf)
    return out;
  const int lx = static_cast<int>(std::lround(left.x)), ly = static_cast<int>(std::lround(left.y));
  const int gx = static_cast<int>(std::lround(guess.x)),
            gy = static_cast<int>(std::lround(guess.y));
  if (!box_inside(L, lx - half_w, ly - half_h, lx + half_w, ly + half_h)) return out;
  if (!box_inside(R, gx - half_w - search_x, gy - half_h - search_y, gx + half_w + search_x,
                  gy + half_h + search_y))
    return out;
  // Column weights: a Gaussian across the patch (sigma_x_px > 0), so that the patch's far
  // sides, at other depths on a curved face, count less; 1 everywhere otherwise.
  std::array<double, 2 * kMaxHalf + 1> wcol{};
  double full = 0;
  for (int dx = -half_w; dx <= half_w; ++dx) {
    const int col = dx + half_w;
    wcol[static_cast<std::size_t>(col)] =
        ps.sigma_x_px > 0 ? std::exp(-0.5 * dx * dx / (ps.sigma_x_px * ps.sigma_x_px)) : 1.0;
  }
  for (int dy = -half_h; dy <= half_h; dy += step)
    for (int dx = -half_w; dx <= half_w; dx += step)
      full += wcol[static_cast<std::size_t>(dx + half_w)];
  const int tw = 2 * half_w + 1, rw = 2 * (half_w + search_x) + 1, rh = 2 * (half_h + search_y) + 1;
  const std::uint8_t* tmask =
      mask_box(ps.mask_left, lx - half_w, ly - half_h, tw, 2 * half_h + 1, 0);
  const int rx0 = gx - half_w - search_x, ry0 = gy - half_h - search_y;
  const std::uint8_t* rmask = mask_box(ps.mask_right, rx0, ry0, rw, rh, 1);
  std::array<double, (2 * kMaxSearch + 1) * (2 * kMaxSearch + 1)> scores{};
  const int w = 2 * search_x + 1;
  double best = -2.0;
  int bi = 0, bj = 0;
  // The template's samples the mask leaves (their place in the search box at offset (0, 0),
  // grey, weight) and the search box's grey, read once: each offset below reads them again.
  const PatchBuffers& pb = patch_buffers(L, R, lx, ly, rx0, ry0, rw, rh, half_w, half_h, search_x,
                                         search_y, step, tmask, tw, wcol);
  // Weighted ZNCC at offset (i, j) over the pixels neither mask covers (-1 when too few).
  auto score_at = [&](int i, int j) {
    double n = 0, st = 0, st2 = 0, s = 0, s2 = 0, c = 0;
    const int shift = j * rw + i;
    for (std::size_t k = 0; k < pb.count; ++k) {
      const int at = pb.at[k] + shift;
      if (!rmask[at]) {
        continue;
      }
      const double wt = pb.weight[k];
      const double t = pb.grey[k], g = pb.box[static_cast<std::size_t>(at)];
      n += wt, st += wt * t, st2 += wt * t * t, s += wt * g, s2 += wt * g * g, c += wt * t * g;
    }
    if (!(n >= ps.min_valid_fraction * full && n > 0)) return -1.0;
    const double vt = st2 - st * st / n, vg = s2 - s * s / n;
    return (vt > n && vg > 0) ? (c - st * s / n) / std::sqrt(vt * vg) : -1.0;  // flat: no match
  };
  auto slot = [&](int i, int j) -> double& {
    return scores[static_cast<std::size_t>((j + search_y) * w + (i + search_x))];
  };
  scores.fill(-2.0);  // -2: not evaluated
  auto visit = [&](int i, int j) {
    if (i < -search_x || i > search_x || j < -search_y || j > search_y || slot(i, j) > -2.0) return;
    const double z = slot(i, j) = score_at(i, j);
    if (z > best) best = z, bi = i, bj = j;
  };
  // Coarse to fine: every other column first, then the neighbours of the best.
  for (int j = -search_y; j <= search_y; ++j)
    for (int i = -search_x; i <= search_x; i += 2) visit(i, j);
  for (int round = 0; round < 4; ++round) {
    const int ci = bi, cj = bj;
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di) visit(ci + di, cj + dj);
    if (ci == bi && cj == bj) break;
  }
  auto at = [&](int i, int j) {
    return scores[static_cast<std::size_t>((j + search_y) * w + (i + search_x))];
  };
  // On the search border the true peak may lie outside: not a match.
  if (best <= -1.0 || bi == -search_x || bi == search_x || bj == -search_y || bj == search_y)
    return out;
  const double fx = parabola_peak(at(bi - 1, bj), best, at(bi + 1, bj));
  const double fy = parabola_peak(at(bi, bj - 1), best, at(bi, bj + 1));
  out.ok = true;
  out.score = best;
  {  // the unmasked weight at the best position
    double n = 0;
    for (int dy = -half_h; dy <= half_h; dy += step)
      for (int dx = -half_w; dx <= half_w; dx += step) {
        const int ry = dy + half_h + search_y + bj, rx = dx + half_w + search_x + bi;
        if (tmask[(dy + half_h) * tw + dx + half_w] && rmask[ry * rw + rx])
          n += wcol[static_cast<std::size_t>(dx + half_w)];
      }
    out.valid_fraction = n / full;
  }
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
  check_range("offset_tau_s", offset_tau_s, 0.0, 5.0, "s");
  check_range("mouth_depth_offset_mm", mouth_depth_offset_mm, -30.0, 30.0, "mm");
}

std::string_view to_string(PairVerdict v) {
  switch (v) {
    case PairVerdict::ok:
      return "ok";
    case PairVerdict::no_face_left:
      return "no_face_left";
    case PairVerdict::no_face_right:
      return "no_face_right";
    case PairVerdict::epipolar_mismatch:
      return "epipolar_mismatch";
    case PairVerdict::no_match:
      return "no_match";
    case PairVerdict::unrefined:
      return "unrefined";
    case PairVerdict::mouth_occluded:
      return "mouth_occluded";
    case PairVerdict::implausible_depth:
      return "implausible_depth";
    case PairVerdict::no_triangulation:
      return "no_triangulation";
    case PairVerdict::head_down:
      return "head_down";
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
    // A face kept on the looser tracking bar (a spoon across it, say) says where it is, not
    // how open its mouth is: its opening is unknown, so it neither starts nor ends a bite.
    f.opening = r.kept_weak ? std::nan("") : std::isfinite(r.opening) ? r.opening : d.gap_ratio;
    f.mouth_width_px = std::hypot(r.shape[54].x - r.shape[48].x, r.shape[54].y - r.shape[48].y);
    f.lips = true;
    f.lip_upper = r.shape[vision::lm::kInnerUpperMid];
    f.lip_lower = r.shape[vision::lm::kInnerLowerMid];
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

// Matches a's feature patch (half sizes as fractions of a's mouth width) into b, around b's
// column and a's row (the cameras sit side by side: the epipolar line runs close to that row),
// +-0.2 mouth widths along it and +-2 px across, left into right and (directions = 2) back.
Observer::Refined Observer::refine(const ViewFeatures& left, const ViewFeatures& right,
                                   vision::PointF ViewFeatures::*point, double half_w_frac,
                                   double half_h_frac, int directions) const {
  Refined r;
  if (!config_.refine_match || !left.image || !right.image || left.mouth_width_px <= 8.0 ||
      right.mouth_width_px <= 8.0)
    return r;
  for (int dir = 0; dir < directions; ++dir) {
    const ViewFeatures& a = dir == 0 ? left : right;
    const ViewFeatures& b = dir == 0 ? right : left;
    const double mw = a.mouth_width_px;
    PatchSearch ps;
    ps.half_w = static_cast<int>(half_w_frac * mw);
    ps.half_h = std::max(3, static_cast<int>(half_h_frac * mw));
    ps.search_x = std::clamp(static_cast<int>(0.2 * mw), 4, kMaxSearch);
    ps.search_y = 2;
    ps.step = std::max(1, static_cast<int>(mw / 16.0));
    ps.sigma_x_px = config_.match_sigma_frac * mw;
    ps.mask_left =
        std::span<const PixelCapsule>(a.mask.data(), static_cast<std::size_t>(a.mask_count));
    ps.mask_right =
        std::span<const PixelCapsule>(b.mask.data(), static_cast<std::size_t>(b.mask_count));
    const vision::PointF pa = a.*point, pb = b.*point;
    const PatchMatch pm = match_patch(*a.image, pa, *b.image, {pb.x, pa.y}, ps);
    r.score = std::max(r.score, pm.score);
    if (!pm.ok || pm.score < config_.min_match_score) continue;
    r.valid_fraction = std::min(r.valid_fraction, pm.valid_fraction);
    r.pairs[static_cast<std::size_t>(r.n++)] =
        dir == 0 ? std::pair{pa, pm.right} : std::pair{pm.right, pa};
  }
  return r;
}

namespace {
// Moves `state` the fraction a of the way toward `target`.
void blend_toward(CameraPointMm& state, const CameraPointMm& target, double a) {
  state.x_mm += a * (target.x_mm - state.x_mm);
  state.y_mm += a * (target.y_mm - state.y_mm);
  state.z_mm += a * (target.z_mm - state.z_mm);
}
}  // namespace

void Observer::filter_offset(double t_s, const CameraPointMm& d) {
  if (!have_offset_) {
    offset_ = d;
  } else {
    blend_toward(offset_, d, blend(std::max(0.0, t_s - last_offset_t_s_), config_.offset_tau_s));
  }
  have_offset_ = true;
  last_offset_t_s_ = t_s;
}

// Temporal filter of the mouth point, restarted on a jump.
void Observer::filter_position(double t_s, const CameraPointMm& p) {
  const double jump = have_position_ ? std::hypot(p.x_mm - position_.x_mm, p.y_mm - position_.y_mm,
                                                  p.z_mm - position_.z_mm)
                                     : 0.0;
  if (!have_position_ || jump > config_.jump_reset_mm) {
    position_ = p;
  } else {
    blend_toward(position_, p, blend(std::max(0.0, t_s - last_t_s_), config_.position_tau_s));
  }
  have_position_ = true;
  last_t_s_ = t_s;
}

void Observer::filter_opening(double t_s, const ViewFeatures& left, const ViewFeatures& right,
                              PairObservation& out) {
  const double raw = (std::isfinite(left.opening) && std::isfinite(right.opening))
                         ? 0.5 * (left.opening + right.opening)
                         : std::nan("");
  out.opening_raw = raw;
  if (!std::isfinite(raw)) return;
  const double a = have_opening_ ? blend(t_s - last_opening_t_s_, config_.opening_tau_s) : 1.0;
  opening_ += a * (raw - opening_);
  have_opening_ = true;
  last_opening_t_s_ = t_s;
  out.obs.opening = opening_;
}

void Observer::reset() {
  have_position_ = false;
  have_offset_ = false;
  have_opening_ = false;
}

std::optional<CameraPointMm> Observer::measure(const Refined::Pairs& pairs, int n, double limit,
                                               const stereo::StereoModel& model,
                                               PairObservation& out) const {
  CameraPointMm q{0, 0, 0};
  for (int k = 0; k < n; ++k) {
    const auto& [l, r] = pairs[static_cast<std::size_t>(k)];
    const stereo::StereoMeasurement m = model.triangulate(px(l), px(r));
    out.epipolar_px = m.epipolar_px;
    if (!m.ok()) {
      out.verdict = PairVerdict::no_triangulation;
      return std::nullopt;
    }
    if (m.epipolar_px > limit) {
      out.verdict = PairVerdict::epipolar_mismatch;
      return std::nullopt;
    }
    q.x_mm += m.point_rig_mm.x_mm / n;
    q.y_mm += m.point_rig_mm.y_mm / n;
    q.z_mm += m.point_rig_mm.z_mm / n;
  }
  if (q.z_mm < config_.min_depth_mm || q.z_mm > config_.max_depth_mm) {
    out.verdict = PairVerdict::implausible_depth;
    return std::nullopt;
  }
  return q;
}

std::optional<CameraPointMm> Observer::measure_nostrils(const ViewFeatures& left,
                                                        const ViewFeatures& right,
                                                        const stereo::StereoModel& model,
                                                        PairObservation& out) const {
  std::optional<CameraPointMm> nostrils;
  if (config_.anchor_to_nostrils) {
    // One direction is enough here: the nostrils anchor the head's motion; the mouth's own
    // offset from them carries both views' average.
    const Refined nr = refine(left, right, &ViewFeatures::nostrils, 0.45, 0.2, 1);
    if (nr.n > 0) nostrils = measure(nr.pairs, nr.n, config_.max_epipolar_px, model, out);
    if (!nostrils && out.verdict == PairVerdict::implausible_depth) return std::nullopt;
  }
  if (!nostrils) {
    const Refined::Pairs detected{{{left.nostrils, right.nostrils}, {}}};
    nostrils = measure(detected, 1, config_.max_epipolar_unrefined_px, model, out);
  }
  return nostrils;
}

Observer::MouthMeasurement Observer::measure_mouth(const ViewFeatures& left,
                                                   const ViewFeatures& right,
                                                   const stereo::StereoModel& model,
                                                   PairObservation& out) const {
  // The mouth pair(s) to triangulate: each view's mouth matched into the other view (both
  // directions, so neither detector's bias dominates), else the detectors' own points.
  Refined mouth = refine(left, right, &ViewFeatures::mouth, 0.6, 0.25);
  out.match_score = mouth.score;
  out.refined = mouth.n > 0;
  std::optional<CameraPointMm> measured;
  if (mouth.n > 0) measured = measure(mouth.pairs, mouth.n, config_.max_epipolar_px, model, out);
  if (!measured) {  // no (consistent) match, e.g. the spoon covers the mouth: the detectors' points
    out.refined = false;
    const Refined::Pairs detected{{{left.mouth, right.mouth}, {}}};
    measured = measure(detected, 1, config_.max_epipolar_unrefined_px, model, out);
  }
  if (measured && out.refined) measured->z_mm -= config_.mouth_depth_offset_mm;
  const bool clean = measured && out.refined && mouth.valid_fraction >= 0.95;
  return {measured, clean};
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
  // The face is one face in both views when its nostrils (which the spoon never covers) agree
  // with the epipolar geometry at a plausible depth: matched from one view into the other, or
  // else the detectors' own nostril points (within the looser limit).
  const std::optional<CameraPointMm> nostrils = measure_nostrils(left, right, model, out);
  if (!nostrils) return out;
  out.obs.face = true;
  const auto [measured, clean] = measure_mouth(left, right, model, out);
  // Without both images there is no matching: the detectors' points are all there is.
  const bool matching = config_.refine_match && left.image != nullptr && right.image != nullptr;
  const bool anchored = config_.anchor_to_nostrils && matching;
  if (measured) {
    out.mouth_raw_mm = *measured;
    if (anchored) {
      // The mouth follows the nostrils with the offset learned while the spoon was clear of it.
      if (clean)
        filter_offset(t_s, {measured->x_mm - nostrils->x_mm, measured->y_mm - nostrils->y_mm,
                            measured->z_mm - nostrils->z_mm});
    } else if (out.refined || !matching) {
      filter_position(t_s, *measured);
    }
  } else {
    out.verdict =
        PairVerdict::mouth_occluded;  // the face is there; its mouth could not be measured
    out.refined = false;
  }
  // Head pitch from the 3D eyes -> mouth (or nostrils) vector: upright it points down (-Y); a
  // dropped head turns it back, away from the cameras (+Z).
  const stereo::StereoMeasurement e = model.triangulate(px(left.eyes), px(right.eyes));
  if (e.ok()) {
    const CameraPointMm q = measured ? *measured : *nostrils;
    const double dy = q.y_mm - e.point_rig_mm.y_mm, dz = q.z_mm - e.point_rig_mm.z_mm;
    out.pitch_deg = std::atan2(dz, -dy) * kRadToDeg;
  }
  out.obs.head_down =
      left.head_down || right.head_down || out.pitch_deg > config_.head_down_pitch_deg;
  if (out.obs.head_down)
    out.verdict = PairVerdict::head_down;
  else if (measured)
    out.verdict = out.refined || !matching ? PairVerdict::ok : PairVerdict::unrefined;
  // A pair measured from the detectors' points alone (the patch match failed) says where the
  // face is, but its depth is not trusted: the filtered position holds.
  if (anchored && have_offset_)
    filter_position(t_s, {nostrils->x_mm + offset_.x_mm, nostrils->y_mm + offset_.y_mm,
                          nostrils->z_mm + offset_.z_mm});
  if (left.lips && right.lips) {
    const stereo::StereoMeasurement up = model.triangulate(px(left.lip_upper), px(right.lip_upper));
    const stereo::StereoMeasurement lo = model.triangulate(px(left.lip_lower), px(right.lip_lower));
    if (up.ok() && lo.ok() && up.epipolar_px <= config_.max_epipolar_unrefined_px &&
        lo.epipolar_px <= config_.max_epipolar_unrefined_px) {
      out.lip_gap_mm = std::hypot(up.point_rig_mm.x_mm - lo.point_rig_mm.x_mm,
                                  up.point_rig_mm.y_mm - lo.point_rig_mm.y_mm,
                                  up.point_rig_mm.z_mm - lo.point_rig_mm.z_mm);
    }
  }
  out.obs.mouth_valid = have_position_;
  out.obs.mouth_cam_mm = position_;
  filter_opening(t_s, left, right, out);
  return out;
}

}  // namespace mealassist::control
