#include "mealassist/stereo/experiment.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "mat3.hpp"

namespace mealassist::stereo {

using namespace detail;

ChessboardObservations simulate_chessboard_views(const StereoCalibration& truth,
                                                 const SimulatedCalibrationConfig& cfg) {
  const PinholeStereoModel model(truth);
  std::mt19937_64 rng(cfg.seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, cfg.noise_px);
  ChessboardObservations obs;
  obs.board_cols = cfg.board_cols;
  obs.board_rows = cfg.board_rows;
  obs.square_mm = cfg.square_mm;
  obs.width_px = truth.left.width_px;
  obs.height_px = truth.left.height_px;
  const auto board = board_points(cfg.board_cols, cfg.board_rows, cfg.square_mm);
  const double half_w = (cfg.board_cols - 1) * cfg.square_mm / 2.0;
  const double half_h = (cfg.board_rows - 1) * cfg.square_mm / 2.0;
  const double margin = 10.0;
  auto inside = [&](const CameraIntrinsics& c, PixelPoint p) {
    return p.x_px >= margin && p.y_px >= margin && p.x_px <= c.width_px - 1 - margin &&
           p.y_px <= c.height_px - 1 - margin;
  };
  for (int attempt = 0; attempt < cfg.views * 200 && static_cast<int>(obs.left.size()) < cfg.views;
       ++attempt) {
    const double z = cfg.min_z_mm + (cfg.max_z_mm - cfg.min_z_mm) * (unit(rng) + 1.0) / 2.0;
    const V3 centre{unit(rng) * 0.3 * z, unit(rng) * 0.2 * z, z};
    const double t = cfg.max_tilt_deg * kDeg;
    // Board axes: x along a row (image right = rig -X), y down the columns (rig -Y), normal +Z.
    const M3 rot = mul(rot_z(unit(rng) * 20.0 * kDeg),
                       mul(rot_x(unit(rng) * t), mul(rot_y(unit(rng) * t), kCamToRigAxes)));
    std::vector<PixelPoint> l, r;
    bool ok = true;
    for (const auto& b : board) {
      const V3 p = add(centre, mul(rot, V3{b[0] - half_w, b[1] - half_h, 0.0}));
      const StereoProjection pr = model.project({p[0], p[1], p[2]});
      if (!pr.visible || !inside(truth.left, pr.left) || !inside(truth.right, pr.right)) {
        ok = false;
        break;
      }
      l.push_back({pr.left.x_px + noise(rng), pr.left.y_px + noise(rng)});
      r.push_back({pr.right.x_px + noise(rng), pr.right.y_px + noise(rng)});
    }
    if (!ok) continue;
    obs.left.push_back(std::move(l));
    obs.right.push_back(std::move(r));
  }
  return obs;
}

std::vector<GridObservations> simulate_grid(const StereoCalibration& truth,
                                            const GridExperimentConfig& cfg) {
  const PinholeStereoModel model(truth);
  std::mt19937_64 rng(cfg.seed);
  std::normal_distribution<double> noise(0.0, cfg.detection.noise_px);
  const int frames = std::max(1, cfg.detection.frames);
  auto detect = [&](double v) {
    const double d = v + (cfg.detection.noise_px > 0 ? noise(rng) : 0.0);
    return cfg.detection.quantize ? std::round(d) : d;
  };
  std::vector<GridObservations> out;
  for (double z : cfg.z_mm) {
    GridObservations g;
    g.z_mm = z;
    for (int i = 0; i < cfg.rows; ++i)
      for (int j = 0; j < cfg.cols; ++j) {
        ++g.points_total;
        const CameraPointMm p{(j - (cfg.cols - 1) / 2.0) * cfg.spacing_mm,
                              ((cfg.rows - 1) / 2.0 - i) * cfg.spacing_mm, z};
        const StereoProjection pr = model.project(p);
        if (!pr.visible || !inside_image(truth.left, pr.left) ||
            !inside_image(truth.right, pr.right))
          continue;  // outside the field of view of a camera
        GridObservation o;
        o.truth_mm = p;
        for (int f = 0; f < frames; ++f) {
          o.left.x_px += detect(pr.left.x_px);
          o.left.y_px += detect(pr.left.y_px);
          o.right.x_px += detect(pr.right.x_px);
          o.right.y_px += detect(pr.right.y_px);
        }
        o.left = {o.left.x_px / frames, o.left.y_px / frames};
        o.right = {o.right.x_px / frames, o.right.y_px / frames};
        g.points.push_back(o);
      }
    out.push_back(std::move(g));
  }
  return out;
}

double GridDistanceResult::worst_percent_of_z() const {
  return std::max({x.worst_mm, y.worst_mm, z.worst_mm}) / z_mm * 100.0;
}

std::vector<GridDistanceResult> evaluate_grid(const StereoModel& model,
                                              const std::vector<GridObservations>& observations) {
  std::vector<GridDistanceResult> out;
  for (const auto& g : observations) {
    GridDistanceResult r;
    r.z_mm = g.z_mm;
    r.points_total = g.points_total;
    for (const auto& o : g.points) {
      GridPointResult pr{o.truth_mm, model.triangulate(o.left, o.right)};
      r.points.push_back(pr);
      if (!pr.measured.ok()) continue;
      ++r.points_measured;
      const double ex = std::abs(pr.measured.point_rig_mm.x_mm - o.truth_mm.x_mm);
      const double ey = std::abs(pr.measured.point_rig_mm.y_mm - o.truth_mm.y_mm);
      const double ez = std::abs(pr.measured.point_rig_mm.z_mm - o.truth_mm.z_mm);
      r.x.mean_mm += ex;
      r.y.mean_mm += ey;
      r.z.mean_mm += ez;
      r.x.worst_mm = std::max(r.x.worst_mm, ex);
      r.y.worst_mm = std::max(r.y.worst_mm, ey);
      r.z.worst_mm = std::max(r.z.worst_mm, ez);
    }
    if (r.points_measured > 0) {
      r.x.mean_mm /= r.points_measured;
      r.y.mean_mm /= r.points_measured;
      r.z.mean_mm /= r.points_measured;
    }
    out.push_back(std::move(r));
  }
  return out;
}

void SpacingAccumulator::add_board(const StereoModel& model, const std::vector<PixelPoint>& left,
                                   const std::vector<PixelPoint>& right, int cols, int rows,
                                   double square_mm) {
  square_ = square_mm;
  const size_t n = static_cast<size_t>(cols * rows);
  if (left.size() != n || right.size() != n) return;
  std::vector<StereoMeasurement> m(n);
  for (size_t k = 0; k < n; ++k) {
    m[k] = model.triangulate(left[k], right[k]);
    ++corners_;
    if (!m[k].ok())
      ++failed_;
    else
      sum_epi_ += m[k].epipolar_px;
  }
  auto spacing = [&](size_t a, size_t b) {
    if (!m[a].ok() || !m[b].ok()) return;
    const CameraPointMm& p = m[a].point_rig_mm;
    const CameraPointMm& q = m[b].point_rig_mm;
    const double s =
        std::sqrt((p.x_mm - q.x_mm) * (p.x_mm - q.x_mm) + (p.y_mm - q.y_mm) * (p.y_mm - q.y_mm) +
                  (p.z_mm - q.z_mm) * (p.z_mm - q.z_mm));
    const double e = s - square_mm;
    ++n_;
    sum_ += s;
    sum_abs_ += std::abs(e);
    sum_sq_ += e * e;
    worst_ = std::max(worst_, std::abs(e));
  };
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const size_t k = static_cast<size_t>(r * cols + c);
      if (c + 1 < cols) spacing(k, k + 1);
      if (r + 1 < rows) spacing(k, k + static_cast<size_t>(cols));
    }
}

SpacingStats SpacingAccumulator::stats() const {
  SpacingStats s;
  s.spacings = n_;
  s.corners_failed = failed_;
  if (n_ > 0) {
    s.mean_mm = sum_ / n_;
    s.mean_abs_error_mm = sum_abs_ / n_;
    s.rms_error_mm = std::sqrt(sum_sq_ / n_);
    s.worst_error_mm = worst_;
  }
  const int ok = corners_ - failed_;
  if (ok > 0) s.mean_epipolar_px = sum_epi_ / ok;
  return s;
}

}  // namespace mealassist::stereo
