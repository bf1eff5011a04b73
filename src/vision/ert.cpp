// The tree cascade of the learned alignment (see align.hpp): the inference of an ensemble of
// regression trees on pixel differences (Kazemi & Sullivan, "One millisecond face alignment
// with an ensemble of regression trees", CVPR 2014), in the form dlib's shape_predictor uses,
// so that a model trained with dlib's trainer gives the same points here; the 68-point trees
// and the lip trees (the 20 mouth points at mouth resolution) share it. Allocation-free.
#include <algorithm>
#include <cmath>

#include "mealassist/vision/align.hpp"
#include "mealassist/vision/landmarks68.hpp"
#include "vision/steps.hpp"

namespace mealassist::vision {

std::size_t ErtLevel::trees() const noexcept {
  const std::size_t per = (std::size_t{1} << depth) - 1;
  return per ? splits.size() / per : 0;
}

std::size_t ErtLevel::reached_leaf(std::size_t tree, const float* f) const noexcept {
  const std::size_t per = (std::size_t{1} << depth) - 1;
  const ErtSplit* sp = splits.data() + tree * per;
  std::size_t node = 0;
  while (node < per) {
    node = sp[node].child(node, f);
  }
  return node - per;
}

void ErtLevel::set_leaves(std::span<const float> values) {
  float mx = 0.0f;
  for (float v : values) mx = std::max(mx, std::fabs(v));
  leaf_scale = mx > 0.0f ? mx / 32767.0f : 1.0f;
  leaves = std::vector<std::int16_t>(values.size());  // owned, and not a copy of the old ones
  std::vector<std::int16_t>& out = leaves.edit();
  for (std::size_t k = 0; k < values.size(); ++k)
    out[k] =
        static_cast<std::int16_t>(std::clamp(std::lround(values[k] / leaf_scale), -32767L, 32767L));
}

namespace {

// Adds n int16 leaves of `len` values to int32 sums (vectorised; the sums cannot overflow:
// <= 10000 trees).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
__attribute__((target_clones("arch=x86-64-v3", "default")))
#endif
void add_leaves(const std::int16_t* const* leaf, std::size_t n, std::size_t len,
                std::int32_t* acc) noexcept {
  for (std::size_t t = 0; t < n; ++t)
    for (std::size_t k = 0; k < len; ++k) acc[k] += leaf[t][k];
}

// Trees are walked in chunks: first every leaf of the chunk is found and its bytes are asked
// for (the leaves, 4.7 MB in all, are not in the cache), then they are added.
constexpr std::size_t kLeafChunk = 32;

// A level's offsets onto the shape: its reached leaves' sums `acc`, the offsets themselves or,
// with a basis, their coefficients times the basis rows.
template <std::size_t N>
void add_offsets(const ErtLevel& lv, const std::array<std::int32_t, 2 * N>& acc,
                 std::array<float, 2 * N>& cur) noexcept {
  if (lv.components > 0) {
    const float* row = lv.basis.data();
    for (std::size_t c = 0; c < static_cast<std::size_t>(lv.components); ++c, row += 2 * N) {
      const float w = lv.leaf_scale * static_cast<float>(acc[c]);
      for (std::size_t k = 0; k < 2 * N; ++k) {
        cur[k] += w * row[k];
      }
    }
  } else {
    for (std::size_t k = 0; k < 2 * N; ++k) {
      cur[k] += lv.leaf_scale * static_cast<float>(acc[k]);
    }
  }
}

// One cascade of N points from the rectangle (x0, y0) - (x1, y1) (pixel-index coordinates):
// out in the alignment's frame. The 68-point trees and the lip trees share it.
template <std::size_t N>
bool run_cascade(const RgbView& img, std::span<const ErtLevel> levels,
                 const std::array<PointF, N>& mean, double x0, double y0, double x1, double y1,
                 AlignScratch& s, std::array<PointF, N>& out,
                 const std::array<PointF, N>* start = nullptr) noexcept {
  if (levels.empty() || !img.valid() || !std::isfinite(x0) || !std::isfinite(y0) ||
      !std::isfinite(x1) || !std::isfinite(y1) || !(x1 - x0 >= 4.0) || !(y1 - y0 >= 4.0) ||
      x1 - x0 > 1e6 || y1 - y0 > 1e6)
    return false;
  std::array<float, 2 * N> cur;  // the first shape: `start`, else the mean
  for (std::size_t k = 0; k < N; ++k) {
    cur[2 * k] = static_cast<float>((start ? *start : mean)[k].x);
    cur[2 * k + 1] = static_cast<float>((start ? *start : mean)[k].y);
  }
  // The mean shape's centre and spread (for the similarity transform to the current shape).
  double mx = 0, my = 0;
  for (const PointF& p : mean) mx += p.x, my += p.y;
  mx /= N;
  my /= N;
  double sf = 0;
  for (const PointF& p : mean) sf += (p.x - mx) * (p.x - mx) + (p.y - my) * (p.y - my);
  if (!(sf > 0)) return false;
  const double sx = x1 - x0, sy = y1 - y0;
  const detail::Channels ch = detail::channels_of(img.order);
  const long W = img.width, H = img.height;
  for (const ErtLevel& lv : levels) {
    if (s.feat.size() < lv.pool()) return false;
    // Least-squares similarity mean -> current: [a -b; b a].
    double cx = 0, cy = 0;
    for (std::size_t k = 0; k < N; ++k) cx += cur[2 * k], cy += cur[2 * k + 1];
    cx /= N;
    cy /= N;
    double num_a = 0, num_b = 0;
    for (std::size_t k = 0; k < N; ++k) {
      const double fx = mean[k].x - mx, fy = mean[k].y - my;
      const double tx = cur[2 * k] - cx, ty = cur[2 * k + 1] - cy;
      num_a += fx * tx + fy * ty;
      num_b += fx * ty - fy * tx;
    }
    const float a = static_cast<float>(num_a / sf), b = static_cast<float>(num_b / sf);
    for (std::size_t i = 0; i < lv.pool(); ++i) {
      const PointF& d = lv.delta[i];
      const std::size_t k = lv.anchor[i];
      const float dx = static_cast<float>(d.x), dy = static_cast<float>(d.y);
      const float u = a * dx - b * dy + cur[2 * k], v = b * dx + a * dy + cur[2 * k + 1];
      const double px = x0 + u * sx, py = y0 + v * sy;
      float val = 0.0f;
      if (px > -1.0 && py > -1.0 && px < static_cast<double>(W) && py < static_cast<double>(H)) {
        // floor(p + 0.5) without the call: p + 1.5 > 0 here, so truncation is the floor (and
        // both sums are exact for |p| < 2^51).
        const long ix = static_cast<long>(px + 1.5) - 1, iy = static_cast<long>(py + 1.5) - 1;
        if (ix >= 0 && iy >= 0 && ix < W && iy < H) {
          const std::uint8_t* q = img.row(static_cast<int>(iy)) + 3 * ix;
          val = ert_grey(q[ch.r], q[ch.g], q[ch.b]);
        }
      }
      s.feat[i] = val;
    }
    const std::size_t per = (std::size_t{1} << lv.depth) - 1;
    const std::size_t leaves = per + 1;
    const std::size_t trees = lv.trees();
    const std::size_t len = lv.leaf_length(2 * N);  // check(): <= 2 N
    const float* f = s.feat.data();
    const std::int16_t* all_leaves = lv.leaves.data();
    std::array<std::int32_t, 2 * N> acc{};
    std::array<const std::int16_t*, kLeafChunk> chunk;
    for (std::size_t t0 = 0; t0 < trees; t0 += kLeafChunk) {
      const std::size_t n = std::min(kLeafChunk, trees - t0);
      // Every tree is complete (depth splits from the root to a leaf): the chunk's trees are
      // walked a level at a time, so their walks, independent, overlap in the pipeline.
      std::array<std::uint32_t, kLeafChunk> node{};
      const ErtSplit* base = lv.splits.data() + t0 * per;
      for (int d = 0; d < lv.depth; ++d)
        for (std::size_t j = 0; j < n; ++j) {
          const ErtSplit& sp = base[j * per + node[j]];
          node[j] = f[sp.a] - f[sp.b] > sp.thresh ? 2 * node[j] + 1 : 2 * node[j] + 2;
        }
      for (std::size_t j = 0; j < n; ++j) {
        const std::size_t t = t0 + j, i = node[j];
        const std::int16_t* leaf = all_leaves + (t * leaves + (i - per)) * len;
        const char* bytes = reinterpret_cast<const char*>(leaf);
        for (std::size_t off = 0; off < len * sizeof(std::int16_t); off += 64)
          __builtin_prefetch(bytes + off);
        // The last line, when the leaf starts one.
        __builtin_prefetch(bytes + len * sizeof(std::int16_t) - 1);
        chunk[j] = leaf;
      }
      add_leaves(chunk.data(), n, len, acc.data());
    }
    add_offsets<N>(lv, acc, cur);
  }
  for (std::size_t k = 0; k < N; ++k) {
    out[k] = {x0 + cur[2 * k] * sx + 0.5, y0 + cur[2 * k + 1] * sy + 0.5};
    if (!std::isfinite(out[k].x) || !std::isfinite(out[k].y)) return false;
  }
  return true;
}

}  // namespace

bool ert_fit(const RgbView& img, const AlignModel& m, double x0, double y0, double x1, double y1,
             AlignScratch& s, Shape68& out) noexcept {
  return run_cascade<kShapePoints>(img, m.ert, m.ert_mean, x0, y0, x1, y1, s, out);
}

bool lip_fit(const RgbView& img, const AlignModel& m, AlignScratch& s, Shape68& shape,
             double from_points) noexcept {
  if (m.lips.empty()) {
    return true;
  }
  const Window w = lip_window(m, shape);
  const double x0 = w.cx - 0.5 - w.side / 2, y0 = w.cy - 0.5 - w.side / 2;
  // With from_points, the first shape in the window's unit square (pixel-index coordinates, as
  // run_cascade's); else the trees' mean.
  std::array<PointF, kLipPoints> start;
  const double a = std::isfinite(from_points) ? std::clamp(from_points, 0.0, 1.0) : 0.0;
  for (std::size_t k = 0; a > 0.0 && k < kLipPoints; ++k) {
    const PointF& p = shape[kLipFirst + k];
    const PointF& q = m.lip_mean[k];
    start[k] = {a * (p.x - 0.5 - x0) / w.side + (1 - a) * q.x,
                a * (p.y - 0.5 - y0) / w.side + (1 - a) * q.y};
  }
  std::array<PointF, kLipPoints> lips;
  if (!run_cascade<kLipPoints>(img, m.lips, m.lip_mean, x0, y0, x0 + w.side, y0 + w.side, s, lips,
                               a > 0.0 ? &start : nullptr)) {
    return false;
  }
  std::copy(lips.begin(), lips.end(), shape.begin() + kLipFirst);
  return true;
}

PointF opening_anchor(const Shape68& shape, int anchor) noexcept {
  if (anchor < kLipPoints) {
    return shape[static_cast<std::size_t>(kLipFirst) + static_cast<std::size_t>(anchor)];
  }
  const auto& pair =
      lm::kInnerLipPairs[static_cast<std::size_t>(std::clamp(anchor - kLipPoints, 0, 2))];
  return {(shape[pair[0]].x + shape[pair[1]].x) / 2, (shape[pair[0]].y + shape[pair[1]].y) / 2};
}

bool opening_tree_pixels(const RgbView& img, const ErtLevel& trees, const Shape68& shape,
                         std::span<float> out) noexcept {
  const PointF l = shape[lm::kMouthCornerLeft], r = shape[lm::kMouthCornerRight];
  const double ex = r.x - l.x, ey = r.y - l.y;  // the mouth frame's x axis, one width long
  if (!img.valid() || out.size() < trees.pool() || !std::isfinite(ex) || !std::isfinite(ey) ||
      !(ex * ex + ey * ey > 1e-6) || ex * ex + ey * ey > 1e12) {
    return false;
  }
  const detail::Channels ch = detail::channels_of(img.order);
  for (std::size_t i = 0; i < trees.pool(); ++i) {
    const PointF a = opening_anchor(shape, trees.anchor[i]);
    const PointF& d = trees.delta[i];
    // The pixel whose area holds the point (alignment frame: pixel k spans k .. k + 1).
    const double px = a.x + d.x * ex - d.y * ey, py = a.y + d.x * ey + d.y * ex;
    float val = 0.0f;
    if (px >= 0.0 && py >= 0.0 && px < img.width && py < img.height) {
      const std::uint8_t* q = img.row(static_cast<int>(py)) + 3 * static_cast<long>(px);
      val = ert_grey(q[ch.r], q[ch.g], q[ch.b]);
    }
    out[i] = val;
  }
  return true;
}

double opening_tree_sum(const ErtLevel& trees, std::span<const float> pixels) noexcept {
  const std::size_t per = (std::size_t{1} << trees.depth) - 1;
  const std::size_t n = trees.trees();
  if (pixels.size() < trees.pool() || trees.leaves.size() != n * (per + 1)) {
    return 0.0;
  }
  std::int64_t sum = 0;
  for (std::size_t t = 0; t < n; ++t) {
    sum += trees.leaves[t * (per + 1) + trees.reached_leaf(t, pixels.data())];
  }
  return trees.leaf_scale * static_cast<double>(sum);
}

}  // namespace mealassist::vision
