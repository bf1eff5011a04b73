// Learned face alignment: descriptor, cascade, scores, model format (see align.hpp).
#include "mealassist/vision/align.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <string>

#include "mealassist/common/error.hpp"
#include "mealassist/vision/landmarks68.hpp"
#include "vision/steps.hpp"

namespace mealassist::vision {

static_assert(std::endian::native == std::endian::little, "the model format is little-endian");

namespace {

constexpr int kMaxPatch = 64;
constexpr float kPi = 3.14159265358979f;

// The hot loops get an AVX2+FMA clone picked at load time (x86-64 with GCC; elsewhere the
// plain code). "arch=x86-64-v3" is chosen by the CPU's features (AVX2, FMA, BMI2, ...): on
// AMD Zen and Intel Core since Haswell alike. ("arch=haswell" is chosen only on a CPU the
// resolver names Haswell; an AMD EPYC gets the plain code from it.)
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define MA_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define MA_CLONES
#endif

// The mean of points a..b (inclusive) of a shape.
PointF mean_of(const Shape68& s, std::size_t a, std::size_t b) noexcept {
  PointF m{};
  for (std::size_t k = a; k <= b; ++k) m.x += s[k].x, m.y += s[k].y;
  const double n = static_cast<double>(b - a + 1);
  return PointF{m.x / n, m.y / n};
}

inline int clampi(long v, int hi) noexcept { return static_cast<int>(std::clamp<long>(v, 0, hi)); }

}  // namespace

MA_CLONES void LinearMap::apply(std::span<const float> x, std::span<float> y) const noexcept {
  const std::size_t c = static_cast<std::size_t>(cols);
  const float* all = w.data();
  const float* bias = all + static_cast<std::size_t>(rows - 1) * c;
  std::copy(bias, bias + c, y.begin());
  float* yp = y.data();
  for (std::size_t r = 0; r + 1 < static_cast<std::size_t>(rows); ++r) {
    const float xr = x[r];
    if (xr == 0.0f) continue;
    const float* wr = all + r * c;
    for (std::size_t k = 0; k < c; ++k) yp[k] += xr * wr[k];
  }
}

double LinearMap::apply1(std::span<const float> x) const noexcept {
  const std::span<const float> wt = w;
  double acc = wt[static_cast<std::size_t>(rows - 1)];
  for (std::size_t r = 0; r + 1 < static_cast<std::size_t>(rows); ++r)
    acc += static_cast<double>(x[r]) * wt[r];
  return acc;
}

std::size_t AlignModel::global_stages() const noexcept {
  std::size_t n = 0;
  while (n < stages.size() && !(n < stage_local.size() && stage_local[n])) ++n;
  return n;
}

Window AlignModel::initial_window(const RectI& c) const noexcept {
  return {c.x + c.width * (0.5 + init_dx), c.y + c.height * (0.5 + init_dy), init_side * c.width};
}

Window AlignModel::window_of(const Shape68& s) const noexcept {
  double mx = 0, my = 0;
  for (const PointF& p : s) mx += p.x, my += p.y;
  mx /= kShapePoints;
  my /= kShapePoints;
  double ss = 0;
  for (const PointF& p : s) ss += (p.x - mx) * (p.x - mx) + (p.y - my) * (p.y - my);
  return {mx, my, window_scale * std::sqrt(ss / kShapePoints)};
}

int stage_input_length(const AlignModel& m, std::size_t stage) noexcept {
  if (stage < m.stage_local.size() && m.stage_local[stage])
    return m.local_spec.length() * static_cast<int>(m.local_points.size());
  return m.face_spec.length();
}

void AlignScratch::reserve(const AlignModel& m) {
  const int n = std::max({m.face_spec.patch, m.mouth_spec.patch, m.local_spec.patch,
                          m.part_spec.patch, m.opening_spec.patch});
  const std::size_t nn = static_cast<std::size_t>(n) * static_cast<std::size_t>(n);
  if (grey.size() < nn) grey.resize(nn);
  if (work.size() < 4 * nn) work.resize(4 * nn);
  const std::size_t h = static_cast<std::size_t>(
      std::max(m.face_spec.cells() * m.face_spec.cells() * (m.face_spec.bins + 1),
               m.mouth_spec.cells() * m.mouth_spec.cells() * (m.mouth_spec.bins + 1)));
  if (hist.size() < 2 * h) hist.resize(2 * h);
  std::size_t d = std::max({h, static_cast<std::size_t>(face_input_length(m)),
                            static_cast<std::size_t>(open_input_length(m))});
  const std::size_t hp =
      static_cast<std::size_t>(m.part_spec.cells() * m.part_spec.cells() * (m.part_spec.bins + 1));
  if (hist.size() < 2 * hp) hist.resize(2 * hp);
  for (std::size_t k = 0; k < m.stages.size(); ++k)
    d = std::max(d, static_cast<std::size_t>(stage_input_length(m, k)));
  const std::size_t hl = static_cast<std::size_t>(m.local_spec.cells() * m.local_spec.cells() *
                                                  (m.local_spec.bins + 1));
  if (hist.size() < 2 * hl) hist.resize(2 * hl);
  const std::size_t ho = static_cast<std::size_t>(m.opening_spec.cells() * m.opening_spec.cells() *
                                                  (m.opening_spec.bins + 1));
  if (hist.size() < 2 * ho) hist.resize(2 * ho);
  d = std::max(d, static_cast<std::size_t>(opening_input_length(m)));
  if (desc.size() < d) desc.resize(d);
  if (delta.size() < 2 * kShapePoints) delta.resize(2 * kShapePoints);
  std::size_t pool = 0;
  for (const ErtLevel& lv : m.ert) pool = std::max(pool, lv.pool());
  for (const ErtLevel& lv : m.lips) {
    pool = std::max(pool, lv.pool());
  }
  pool = std::max(pool, m.opening_trees.pool());
  if (feat.size() < pool) feat.resize(pool);
}

// long function: one AVX2+FMA clone (MA_CLONES) of the whole descriptor; its passes share the
// clone's vector code and rounding, which helpers outside the clone would not.
MA_CLONES bool window_descriptor(const RgbView& img, const Window& w, const HogSpec& spec,
                                 AlignScratch& s, std::span<float> out) noexcept {
  const int n = spec.patch, C = spec.cells(), nb = spec.bins;
  if (!img.valid() || !std::isfinite(w.cx) || !std::isfinite(w.cy) || !std::isfinite(w.side) ||
      w.side < 4.0 || w.side > 1e6 || n > kMaxPatch || n < 4 ||
      s.grey.size() < static_cast<std::size_t>(n * n) ||
      s.work.size() < 4 * static_cast<std::size_t>(n * n) ||
      s.hist.size() < static_cast<std::size_t>(C * C * (nb + 1)) ||
      out.size() < static_cast<std::size_t>(spec.length()))
    return false;
  const detail::Channels ch = detail::channels_of(img.order);
  const double step = w.side / n;
  const double off = step >= 2.0 ? step / 4.0 : 0.0;
  std::array<int, kMaxPatch> xa{}, xb{}, ya{}, yb{};
  for (int j = 0; j < n; ++j) {
    const double x = w.cx + (j + 0.5 - n / 2.0) * step - 0.5;
    xa[static_cast<std::size_t>(j)] = clampi(std::lround(x - off), img.width - 1);
    xb[static_cast<std::size_t>(j)] = clampi(std::lround(x + off), img.width - 1);
    const double y = w.cy + (j + 0.5 - n / 2.0) * step - 0.5;
    ya[static_cast<std::size_t>(j)] = clampi(std::lround(y - off), img.height - 1);
    yb[static_cast<std::size_t>(j)] = clampi(std::lround(y + off), img.height - 1);
  }
  float* g = s.grey.data();
  for (int i = 0; i < n; ++i) {
    const std::uint8_t* r0 = img.row(ya[static_cast<std::size_t>(i)]);
    const std::uint8_t* r1 = img.row(yb[static_cast<std::size_t>(i)]);
    for (int j = 0; j < n; ++j) {
      const std::size_t a = static_cast<std::size_t>(xa[static_cast<std::size_t>(j)]) * 3;
      const std::size_t b = static_cast<std::size_t>(xb[static_cast<std::size_t>(j)]) * 3;
      auto grey = [&](const std::uint8_t* p) { return p[ch.r] + 2 * p[ch.g] + p[ch.b]; };
      g[i * n + j] =
          static_cast<float>(grey(r0 + a) + grey(r0 + b) + grey(r1 + a) + grey(r1 + b)) / 16.0f;
    }
  }
  const std::size_t cells = static_cast<std::size_t>(C) * static_cast<std::size_t>(C);
  float* hist = s.hist.data();
  float* cmean = hist + cells * static_cast<std::size_t>(nb);
  std::fill(hist, hist + cells * static_cast<std::size_t>(nb + 1), 0.0f);
  const float bin_scale = static_cast<float>(nb) / kPi;
  // Pass 1: central differences (one-sided at the patch border).
  const std::size_t nn = static_cast<std::size_t>(n) * static_cast<std::size_t>(n);
  float* gxa = s.work.data();
  float* gya = gxa + nn;
  float* mga = gya + nn;
  float* bna = mga + nn;
  for (int i = 0; i < n; ++i) {
    const float* row = g + i * n;
    const float* up = g + std::max(i - 1, 0) * n;
    const float* dn = g + std::min(i + 1, n - 1) * n;
    float* gxr = gxa + i * n;
    float* gyr = gya + i * n;
    gxr[0] = row[1] - row[0];
    for (int j = 1; j + 1 < n; ++j) gxr[j] = row[j + 1] - row[j - 1];
    gxr[n - 1] = row[n - 1] - row[n - 2];
    for (int j = 0; j < n; ++j) gyr[j] = dn[j] - up[j];
  }
  // Pass 2 (vectorised): magnitude and fractional orientation bin (unsigned, 0 .. pi).
  for (std::size_t k = 0; k < nn; ++k) {
    const float x = gxa[k], y = gya[k];
    const float ax = std::fabs(x), ay = std::fabs(y);
    const float mx = std::max(ax, ay), mn = std::min(ax, ay);
    const float a = mn / std::max(mx, 1e-30f), q = a * a;
    float r = ((-0.0464964749f * q + 0.15931422f) * q - 0.327622764f) * q * a + a;
    r = ay > ax ? kPi / 2 - r : r;
    r = x < 0 ? kPi - r : r;
    r = y < 0 ? kPi - r : r;  // -r + pi: unsigned orientation
    mga[k] = std::sqrt(x * x + y * y);
    bna[k] = r * bin_scale - 0.5f;
  }
  // Pass 3: scatter into the cells' histograms (linear between the two nearest bins).
  for (int i = 0; i < n; ++i) {
    const int ci = std::min(i / spec.cell, C - 1);
    for (int j = 0; j < n; ++j) {
      const std::size_t k = static_cast<std::size_t>(i * n + j);
      const std::size_t c = static_cast<std::size_t>(ci * C + std::min(j / spec.cell, C - 1));
      cmean[c] += g[k];
      const float mag = mga[k];
      if (mag == 0.0f) continue;
      const float b = bna[k];
      int b0 = static_cast<int>(std::floor(b));
      const float f = b - static_cast<float>(b0);
      if (b0 < 0) b0 += nb;
      if (b0 >= nb) b0 -= nb;
      const int b1 = b0 + 1 == nb ? 0 : b0 + 1;
      float* h = hist + c * static_cast<std::size_t>(nb);
      h[b0] += mag * (1.0f - f);
      h[b1] += mag * f;
    }
  }
  // Energy of each cell, then normalise by the 3 x 3 neighbourhood.
  std::array<float, (kMaxPatch / 2) * (kMaxPatch / 2)> energy{};
  for (std::size_t c = 0; c < cells; ++c) {
    float e = 0;
    for (int k = 0; k < nb; ++k)
      e += hist[c * static_cast<std::size_t>(nb) + static_cast<std::size_t>(k)] *
           hist[c * static_cast<std::size_t>(nb) + static_cast<std::size_t>(k)];
    energy[c] = e;
  }
  float* o = out.data();
  const float eps = 100.0f * static_cast<float>(spec.cell * spec.cell);
  for (int ci = 0; ci < C; ++ci)
    for (int cj = 0; cj < C; ++cj) {
      float e = eps;
      for (int di = -1; di <= 1; ++di)
        for (int dj = -1; dj <= 1; ++dj) {
          const int a = std::clamp(ci + di, 0, C - 1), b = std::clamp(cj + dj, 0, C - 1);
          e += energy[static_cast<std::size_t>(a * C + b)];
        }
      const float inv = 1.0f / std::sqrt(e);
      const float* h = hist + static_cast<std::size_t>(ci * C + cj) * static_cast<std::size_t>(nb);
      for (int k = 0; k < nb; ++k) *o++ = std::min(h[k] * inv, 0.3f);
    }
  // Cell mean grey as a z-score over the window (x 0.1: the histograms' scale).
  double m = 0, m2 = 0;
  for (std::size_t c = 0; c < cells; ++c) m += cmean[c];
  m /= static_cast<double>(cells);
  for (std::size_t c = 0; c < cells; ++c) m2 += (cmean[c] - m) * (cmean[c] - m);
  const double per = static_cast<double>(spec.cell * spec.cell);
  const double sd = std::sqrt(m2 / static_cast<double>(cells)) / per;
  for (std::size_t c = 0; c < cells; ++c) {
    const double z = (cmean[c] - m) / per / (sd + 2.0);
    *o++ = static_cast<float>(0.1 * std::clamp(z, -3.0, 3.0));
  }
  return true;
}

Shape68 place_mean_shape(const AlignModel& m, const Window& w) noexcept {
  Shape68 s{};
  for (std::size_t k = 0; k < s.size(); ++k)
    s[k] = {w.cx + m.mean_shape[k].x * w.side, w.cy + m.mean_shape[k].y * w.side};
  return s;
}

bool stage_descriptor(const RgbView& img, const AlignModel& m, std::size_t stage,
                      const Shape68& shape, AlignScratch& s, std::span<float> out) noexcept {
  const Window w = m.window_of(shape);
  if (!(stage < m.stage_local.size() && m.stage_local[stage]))
    return window_descriptor(img, w, m.face_spec, s, out);
  const std::size_t len = static_cast<std::size_t>(m.local_spec.length());
  if (out.size() < len * m.local_points.size()) return false;
  for (std::size_t i = 0; i < m.local_points.size(); ++i) {
    const PointF& p = shape[static_cast<std::size_t>(m.local_points[i])];
    if (!window_descriptor(img, {p.x, p.y, m.local_scale * w.side}, m.local_spec, s,
                           out.subspan(i * len, len)))
      return false;
  }
  return true;
}

namespace {
// Stages first .. first + count - 1 from `shape`; with `gated`, each stage's input is first
// scored by the model's gate for it (if any); a non-empty `inputs` gets each stage's input,
// one after the other. 1 all ran, 0 a gate said no, -1 a degenerate window (or `inputs` too
// short).
int run_stages(const RgbView& img, const AlignModel& m, std::size_t first, std::size_t count,
               AlignScratch& s, Shape68& shape, bool gated, std::span<float> inputs = {}) noexcept {
  std::size_t recorded = 0;
  for (std::size_t st = first; st < first + count && st < m.stages.size(); ++st) {
    const Window w = m.window_of(shape);
    const std::size_t len = static_cast<std::size_t>(stage_input_length(m, st));
    if (s.desc.size() < len ||
        !stage_descriptor(img, m, st, shape, s, std::span<float>(s.desc.data(), len)))
      return -1;
    const std::span<const float> in(s.desc.data(), len);
    if (!inputs.empty()) {
      if (inputs.size() < recorded + len) return -1;
      std::copy(in.begin(), in.end(), inputs.begin() + static_cast<std::ptrdiff_t>(recorded));
      recorded += len;
    }
    if (gated && st < m.scan_gate.size()) {
      // check() guarantees these sizes; a model not checked is refused here, not read past.
      if (st >= m.scan_gate_threshold.size() || m.scan_gate[st].rows != static_cast<int>(len) + 1 ||
          m.scan_gate[st].cols != 1 || m.scan_gate[st].w.size() != len + 1)
        return -1;
      if (!(m.scan_gate[st].apply1(in) > m.scan_gate_threshold[st])) return 0;
    }
    m.stages[st].apply(in, std::span<float>(s.delta.data(), 2 * kShapePoints));
    for (std::size_t k = 0; k < shape.size(); ++k) {
      shape[k].x += s.delta[2 * k] * w.side;
      shape[k].y += s.delta[2 * k + 1] * w.side;
    }
  }
  return 1;
}
}  // namespace

bool align_from(const RgbView& img, const AlignModel& m, std::size_t first, std::size_t count,
                AlignScratch& s, Shape68& shape) noexcept {
  return run_stages(img, m, first, count, s, shape, false) == 1;
}

int align_scan(const RgbView& img, const AlignModel& m, AlignScratch& s, Shape68& shape,
               bool gated) noexcept {
  return run_stages(img, m, 0, m.global_stages(), s, shape, gated);
}

bool align_recording(const RgbView& img, const AlignModel& m, std::size_t count, AlignScratch& s,
                     Shape68& shape, std::span<float> inputs) noexcept {
  return !inputs.empty() && run_stages(img, m, 0, count, s, shape, false, inputs) == 1;
}

bool align(const RgbView& img, const AlignModel& m, const Window& start, AlignScratch& s,
           Shape68& out, bool all) noexcept {
  if (!std::isfinite(start.side) || start.side < 4.0) return false;
  out = place_mean_shape(m, start);
  const std::size_t g = m.global_stages();
  if (!align_from(img, m, 0, g, s, out)) return false;
  if (!ert_from_window(img, m, s, out)) return false;
  return !all || align_from(img, m, g, m.stages.size() - g, s, out);
}

bool ert_from_window(const RgbView& img, const AlignModel& m, AlignScratch& s,
                     Shape68& shape) noexcept {
  if (m.ert.empty()) return true;
  // The window's square in pixel-index coordinates (centres at integers).
  const Window w = m.window_of(shape);
  const double x0 = w.cx - 0.5 - w.side / 2, y0 = w.cy - 0.5 - w.side / 2;
  return ert_fit(img, m, x0, y0, x0 + w.side, y0 + w.side, s, shape);
}

int face_input_length(const AlignModel& m) noexcept {
  return m.face_spec.length() + (m.face_parts ? 4 * m.part_spec.length() : 0);
}

bool face_descriptor(const RgbView& img, const AlignModel& m, const Shape68& shape, AlignScratch& s,
                     std::span<float> out) noexcept {
  const std::size_t len = static_cast<std::size_t>(m.face_spec.length());
  if (out.size() < static_cast<std::size_t>(face_input_length(m))) return false;
  const Window w = m.window_of(shape);
  if (!window_descriptor(img, w, m.face_spec, s, out.first(len))) return false;
  if (!m.face_parts) return true;
  const std::array<PointF, 4> at = {mean_of(shape, lm::kEyeLeftFirst, lm::kEyeLeftLast),
                                    mean_of(shape, lm::kEyeRightFirst, lm::kEyeRightLast),
                                    mean_of(shape, lm::kNoseFirst, lm::kNoseLast),
                                    mean_of(shape, lm::kMouthFirst, lm::kMouthLast)};
  const std::size_t pl = static_cast<std::size_t>(m.part_spec.length());
  for (std::size_t i = 0; i < at.size(); ++i)
    if (!window_descriptor(img, {at[i].x, at[i].y, m.part_scale * w.side}, m.part_spec, s,
                           out.subspan(len + i * pl, pl)))
      return false;
  return true;
}

double face_score(const RgbView& img, const AlignModel& m, const Shape68& shape,
                  AlignScratch& s) noexcept {
  const std::size_t len = static_cast<std::size_t>(face_input_length(m));
  if (s.desc.size() < len ||
      !face_descriptor(img, m, shape, s, std::span<float>(s.desc.data(), len)))
    return std::nan("");
  return m.face.apply1(std::span<const float>(s.desc.data(), len));
}

int scan_windows(int width, int height, int sizes, double min_side, double step_frac,
                 std::span<Window> out) noexcept {
  // (A side or step that is not a positive finite number of pixels would never fit.)
  if (sizes < 1 || sizes > 64 || width < 1 || height < 1 || !std::isfinite(min_side) ||
      !std::isfinite(step_frac) || !(min_side * width >= 1.0) ||
      !(step_frac * min_side * width >= 0.5))
    return 0;
  const int budget = static_cast<int>(out.size()) / sizes;
  if (budget < 1) return 0;
  auto count = [](double length, double side, double step) {
    if (!(length > side)) return 1;
    const double q = std::floor((length - side) / step + 1e-9);  // 1e-9: an exact fit counts
    return 1 + static_cast<int>(std::min(q, 4096.0));
  };
  int n = 0;
  double side = min_side * width;
  for (int k = 0; k < sizes; ++k, side *= 4.0 / 3.0) {
    double step = step_frac * side;
    int nx = count(width, side, step), ny = count(height, side, step);
    while (nx * ny > budget) {
      step *= std::sqrt(static_cast<double>(nx * ny) / budget) * 1.01;
      nx = count(width, side, step);
      ny = count(height, side, step);
    }
    const double x0 = (width - (nx - 1) * step) / 2.0, y0 = (height - (ny - 1) * step) / 2.0;
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        out[static_cast<std::size_t>(n++)] = {x0 + i * step, y0 + j * step, side};
  }
  return n;
}

namespace {
// The square centred on the mouth's 20 points, side `scale` x the corner distance.
Window mouth_square(const Shape68& p, double scale) noexcept {
  const ShapePoints d = derive(p);
  const PointF l = p[lm::kMouthCornerLeft], r = p[lm::kMouthCornerRight];
  return {d.mouth.x, d.mouth.y, scale * std::hypot(r.x - l.x, r.y - l.y)};
}
}  // namespace

Window mouth_window(const AlignModel& m, const Shape68& p) noexcept {
  return mouth_square(p, m.mouth_scale);
}

Window lip_window(const AlignModel& m, const Shape68& shape) noexcept {
  return mouth_square(shape, m.lip_scale);
}

int open_input_length(const AlignModel& m) noexcept {
  return m.mouth_spec.length() + (m.open_shape ? kOpenShapeFeatures : 0);
}

namespace {
// The kOpenShapeFeatures of the lips: the 20 mouth points in the mouth frame, then the gap.
bool lip_shape_features(const Shape68& shape, std::span<float> out) noexcept {
  const PointF c = mean_of(shape, lm::kMouthFirst, lm::kMouthLast);
  const PointF l = shape[lm::kMouthCornerLeft], r = shape[lm::kMouthCornerRight];
  const double ex = r.x - l.x, ey = r.y - l.y;
  const double w2 = ex * ex + ey * ey;
  if (!(w2 > 1e-6) || !std::isfinite(w2)) return false;
  for (std::size_t k = lm::kMouthFirst; k <= lm::kMouthLast; ++k) {
    const double dx = shape[k].x - c.x, dy = shape[k].y - c.y;
    out[2 * (k - lm::kMouthFirst)] = static_cast<float>((dx * ex + dy * ey) / w2);
    out[2 * (k - lm::kMouthFirst) + 1] = static_cast<float>((-dx * ey + dy * ex) / w2);
  }
  out[40] = static_cast<float>(derive(shape).gap_ratio);
  return true;
}
}  // namespace

bool open_descriptor(const RgbView& img, const AlignModel& m, const Shape68& shape, AlignScratch& s,
                     std::span<float> out) noexcept {
  const std::size_t len = static_cast<std::size_t>(m.mouth_spec.length());
  if (out.size() < static_cast<std::size_t>(open_input_length(m))) return false;
  if (!window_descriptor(img, mouth_window(m, shape), m.mouth_spec, s, out.first(len)))
    return false;
  if (!m.open_shape) return true;
  return lip_shape_features(shape, out.subspan(len, kOpenShapeFeatures));
}

int opening_input_length(const AlignModel& m) noexcept {
  return m.opening_spec.length() + kOpenShapeFeatures;
}

bool opening_descriptor(const RgbView& img, const AlignModel& m, const Shape68& shape,
                        AlignScratch& s, std::span<float> out) noexcept {
  const std::size_t len = static_cast<std::size_t>(m.opening_spec.length());
  if (out.size() < static_cast<std::size_t>(opening_input_length(m))) return false;
  const PointF c = mean_of(shape, lm::kInnerLipFirst, lm::kMouthLast);
  const PointF l = shape[lm::kMouthCornerLeft], r = shape[lm::kMouthCornerRight];
  const Window w{c.x, c.y, m.opening_scale * std::hypot(r.x - l.x, r.y - l.y)};
  if (!window_descriptor(img, w, m.opening_spec, s, out.first(len))) return false;
  return lip_shape_features(shape, out.subspan(len, kOpenShapeFeatures));
}

double realign(const RgbView& img, const AlignModel& m, AlignScratch& s, Shape68& shape) noexcept {
  const std::size_t g = m.global_stages();
  if (g > 0 && !align_from(img, m, g - 1, 1, s, shape)) {
    return std::nan("");
  }
  if (!ert_from_window(img, m, s, shape)) {
    return std::nan("");
  }
  return face_score(img, m, shape, s);
}

int refine_alignment(const RgbView& img, const AlignModel& m, int passes, AlignScratch& s,
                     Shape68& shape, double& score) noexcept {
  int kept = 0;
  for (; kept < passes; ++kept) {
    Shape68 sh = shape;
    const double v = realign(img, m, s, sh);
    if (!std::isfinite(v) || !(v > score || std::isnan(score))) {
      break;
    }
    shape = sh;
    score = v;
  }
  return kept;
}

double open_score(const RgbView& img, const AlignModel& m, const Shape68& shape,
                  AlignScratch& s) noexcept {
  const std::size_t len = static_cast<std::size_t>(open_input_length(m));
  if (s.desc.size() < len ||
      !open_descriptor(img, m, shape, s, std::span<float>(s.desc.data(), len)))
    return std::nan("");
  return m.open.apply1(std::span<const float>(s.desc.data(), len));
}

double mouth_opening(const RgbView& img, const AlignModel& m, const Shape68& shape, AlignScratch& s,
                     bool trees) noexcept {
  double opening = derive(shape).gap_ratio;
  if (m.has_opening()) {
    const std::size_t n = static_cast<std::size_t>(opening_input_length(m));
    if (s.desc.size() < n ||
        !opening_descriptor(img, m, shape, s, std::span<float>(s.desc.data(), n)))
      return std::nan("");
    opening =
        std::clamp(opening + m.opening.apply1(std::span<const float>(s.desc.data(), n)), 0.0, 1.0);
  }
  if (trees && m.has_opening_trees()) {
    if (!opening_tree_pixels(img, m.opening_trees, shape, s.feat)) {
      return std::nan("");
    }
    const double trees_say = opening_tree_sum(m.opening_trees, s.feat);
    opening = std::clamp(opening + std::min(trees_say, m.opening_tree_raise), 0.0, 1.0);
  }
  return std::isfinite(opening) ? opening : std::nan("");
}

MouthReading mouth_reading(const RgbView& img, const AlignModel& m, const Shape68& shape,
                           AlignScratch& s) noexcept {
  MouthReading r;
  r.open_score = open_score(img, m, shape, s);
  if (!std::isfinite(r.open_score)) return {std::nan(""), std::nan("")};
  r.opening = mouth_opening(img, m, shape, s);
  return r;
}

ShapePoints derive(const Shape68& s) noexcept {
  auto mean = [&](std::size_t a, std::size_t b) { return mean_of(s, a, b); };
  ShapePoints d;
  d.nostril_left = mean(lm::kNostrilLeftA, lm::kNostrilLeftB);
  d.nostril_right = mean(lm::kNostrilRightA, lm::kNostrilRightB);
  d.nostril_mid = mean(lm::kNostrilLeftA, lm::kNostrilRightB);
  d.mouth = mean(lm::kMouthFirst, lm::kMouthLast);
  d.eye_left = s[lm::kEyeLeftOuter];
  d.eye_right = s[lm::kEyeRightOuter];
  auto dist = [&](std::size_t a, std::size_t b) {
    return std::hypot(s[a].x - s[b].x, s[a].y - s[b].y);
  };
  const double wdt = dist(lm::kMouthCornerLeft, lm::kMouthCornerRight);
  double gap = 0.0;
  for (const auto& [up, low] : lm::kInnerLipPairs) {
    gap += dist(up, low);
  }
  d.gap_ratio = wdt > 0 ? gap / 3.0 / wdt : 0.0;
  return d;
}

// ---- model format: "MAAL", int32 version, then fields in order (int32 / float32) ----
namespace {
// 3 to 8 are read too (then no leaf bases; 3 to 7: no opening trees; 3 to 6: no lip trees;
// 3 to 5: no opening regressor; 3, 4: no scan gate; 3: open_shape = 0).
constexpr std::uint32_t kVersion = 9;

class Writer {
 public:
  void i32(std::int32_t v) { put(&v, 4); }
  void i16(std::int16_t v) { put(&v, 2); }
  void f32(double v) {
    const float f = static_cast<float>(v);
    put(&f, 4);
  }
  void spec(const HogSpec& h) {
    i32(h.patch);
    i32(h.cell);
    i32(h.bins);
  }
  void map(const LinearMap& m) {
    i32(m.rows);
    i32(m.cols);
    put(m.w.data(), m.w.size() * 4);
  }
  std::vector<std::byte> bytes;

 private:
  void put(const void* p, std::size_t n) {
    const auto* b = static_cast<const std::byte*>(p);
    bytes.insert(bytes.end(), b, b + n);
  }
};

class Reader {
 public:
  explicit Reader(std::span<const std::byte> b) : b_(b) {}
  std::int32_t i32(const char* what) {
    std::int32_t v;
    get(&v, 4, what);
    return v;
  }
  std::int16_t i16(const char* what) {
    std::int16_t v;
    get(&v, 2, what);
    return v;
  }
  std::size_t left() const { return b_.size() - pos_; }
  double f32(const char* what) {
    float f;
    get(&f, 4, what);
    if (!std::isfinite(f)) fail(std::string(what) + " is not a finite number");
    return f;
  }
  HogSpec spec(const char* what) {
    HogSpec h;
    h.patch = i32(what);
    h.cell = i32(what);
    h.bins = i32(what);
    if (h.patch < 4 || h.patch > kMaxPatch || h.cell < 1 || h.patch % h.cell != 0 ||
        h.patch / h.cell > kMaxPatch / 2 || h.bins < 2 || h.bins > 36)
      fail(std::string(what) + " has an impossible descriptor layout");
    return h;
  }
  LinearMap map(const char* what, int rows, int cols) {
    LinearMap m;
    m.rows = i32(what);
    m.cols = i32(what);
    if (m.rows != rows || m.cols != cols)
      fail(std::string(what) + " is " + std::to_string(m.rows) + " x " + std::to_string(m.cols) +
           ", expected " + std::to_string(rows) + " x " + std::to_string(cols));
    const std::size_t n = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
    if ((b_.size() - pos_) / 4 < n) fail(std::string("truncated at ") + what);  // before allocating
    m.w = array<float>(n);
    for (float v : m.w)
      if (!std::isfinite(v)) fail(std::string(what) + " holds a non-finite weight");
    return m;
  }
  bool done() const { return pos_ == b_.size(); }
  /// The next n numbers of type T (the caller checked that they are there): read in place
  /// when the bytes outlive the model (borrow(), parse_static) and are aligned for T, else
  /// copied. The file stores them little-endian, as the static_assert above requires of the
  /// machine; the bytes read in place are the built-in model's, defined in assembly, never as
  /// objects of another type.
  template <class T>
  ModelArray<T> array(std::size_t n) {
    if ((b_.size() - pos_) / sizeof(T) < n) {
      fail("truncated");
    }
    const std::byte* at = b_.data() + pos_;
    pos_ += n * sizeof(T);
    if (borrow_ && reinterpret_cast<std::uintptr_t>(at) % alignof(T) == 0) {
      return ModelArray<T>::borrow(std::span<const T>(reinterpret_cast<const T*>(at), n));
    }
    std::vector<T> values(n);
    std::memcpy(values.data(), at, n * sizeof(T));
    return values;
  }
  void borrow() { borrow_ = true; }
  [[noreturn]] static void fail(const std::string& why) {
    throw ConfigError("face alignment model: " + why);
  }

 private:
  void get(void* p, std::size_t n, const char* what) {
    if (b_.size() - pos_ < n) fail(std::string("truncated at ") + what);
    std::memcpy(p, b_.data() + pos_, n);
    pos_ += n;
  }
  std::span<const std::byte> b_;
  std::size_t pos_ = 0;
  bool borrow_ = false;
};

// One level of a tree cascade: its feature pixels (anchors 0 .. anchors - 1), trees (splits)
// and leaves (leaf_values numbers each; from version 9, the leaves' basis first, when it has
// one, and then a leaf holds its coefficients).
ErtLevel read_ert_level(Reader& r, int anchors, std::size_t leaf_values, std::int32_t version) {
  ErtLevel lv;
  const auto pool = r.i32("feature pixel count");
  if (pool < 2 || pool > 4096)
    Reader::fail("feature pixel count " + std::to_string(pool) + " is not 2..4096");
  if (r.left() / 12 < static_cast<std::size_t>(pool))
    Reader::fail("truncated at the feature pixels");
  for (int i = 0; i < pool; ++i) {
    const auto a = r.i32("feature anchor");
    if (a < 0 || a >= anchors)
      Reader::fail("feature anchor " + std::to_string(a) + " is not 0.." +
                   std::to_string(anchors - 1));
    lv.anchor.push_back(static_cast<std::uint8_t>(a));
    const double dx = r.f32("feature offset"), dy = r.f32("feature offset");
    lv.delta.push_back({dx, dy});
  }
  const auto trees = r.i32("tree count");
  lv.depth = r.i32("tree depth");
  if (trees < 1 || trees > 10000 || lv.depth < 1 || lv.depth > 8)
    Reader::fail("tree count " + std::to_string(trees) + " / depth " + std::to_string(lv.depth) +
                 " is not 1..10000 / 1..8");
  const std::size_t per = (std::size_t{1} << lv.depth) - 1;
  const std::size_t nt = static_cast<std::size_t>(trees);
  if (r.left() / 12 / per < nt) Reader::fail("truncated at the tree splits");  // before allocating
  lv.splits.resize(nt * per);
  for (ErtSplit& sp : lv.splits) {
    const auto a = r.i32("split pixel"), b = r.i32("split pixel");
    if (a < 0 || b < 0 || a >= pool || b >= pool)
      Reader::fail("split pixel index out of the feature pixels");
    sp.a = static_cast<std::uint16_t>(a);
    sp.b = static_cast<std::uint16_t>(b);
    sp.thresh = static_cast<float>(r.f32("split threshold"));
  }
  lv.leaf_scale = static_cast<float>(r.f32("leaf scale"));
  if (!(lv.leaf_scale > 0)) Reader::fail("leaf scale must be positive");
  if (version >= 9) {
    lv.components = r.i32("leaf basis size");
    if (lv.components < 0 || static_cast<std::size_t>(lv.components) >= leaf_values) {
      Reader::fail("leaf basis size " + std::to_string(lv.components) + " is not 0.." +
                   std::to_string(leaf_values - 1));
    }
    const std::size_t n = static_cast<std::size_t>(lv.components) * leaf_values;
    if (r.left() / 4 < n) {
      Reader::fail("truncated at the leaf basis");
    }
    lv.basis.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      lv.basis.push_back(static_cast<float>(r.f32("leaf basis")));
    }
  }
  const std::size_t leaf_len = (per + 1) * lv.leaf_length(leaf_values);
  if (r.left() / (2 * leaf_len) < nt) Reader::fail("truncated at the tree leaves");
  lv.leaves = r.array<std::int16_t>(nt * leaf_len);
  return lv;
}

// The tree cascade (file version 3): its mean shape and levels.
void read_trees(Reader& r, AlignModel& m, std::int32_t version) {
  const auto levels = r.i32("tree level count");
  if (levels < 0 || levels > 32)
    Reader::fail("tree level count " + std::to_string(levels) + " is not 0..32");
  if (levels > 0)
    for (PointF& p : m.ert_mean) p.x = r.f32("tree mean shape"), p.y = r.f32("tree mean shape");
  for (int l = 0; l < levels; ++l)
    m.ert.push_back(read_ert_level(r, kShapePoints, std::size_t{2} * kShapePoints, version));
}

// The lip trees (file version 7): their window scale, mean shape and levels.
void read_lips(Reader& r, AlignModel& m, std::int32_t version) {
  const auto levels = r.i32("lip tree level count");
  if (levels < 0 || levels > 32) {
    Reader::fail("lip tree level count " + std::to_string(levels) + " is not 0..32");
  }
  if (levels == 0) {
    return;
  }
  m.lip_scale = r.f32("lip_scale");
  if (!(m.lip_scale > 0 && m.lip_scale < 10)) {
    Reader::fail("lip_scale must be in (0, 10)");
  }
  for (PointF& p : m.lip_mean) {
    p.x = r.f32("lip mean shape"), p.y = r.f32("lip mean shape");
  }
  for (int l = 0; l < levels; ++l) {
    m.lips.push_back(read_ert_level(r, kLipPoints, std::size_t{2} * kLipPoints, version));
  }
}

// The opening trees (file version 8): 0 for none, else 1, one tree level of scalar leaves and
// the most they may raise the opening.
void read_opening_trees(Reader& r, AlignModel& m, std::int32_t version) {
  const auto has = r.i32("opening tree count");
  if (has != 0 && has != 1) {
    Reader::fail("opening tree count " + std::to_string(has) + " is not 0 or 1");
  }
  if (has == 1) {
    m.opening_trees = read_ert_level(r, kOpeningAnchors, 1, version);
    m.opening_tree_raise = r.f32("opening_tree_raise");
    if (!(m.opening_tree_raise >= 0 && m.opening_tree_raise <= 1)) {
      Reader::fail("opening_tree_raise must be in 0..1");
    }
  }
}

void write_levels(Writer& w, const std::vector<ErtLevel>& levels, int version) {
  for (const ErtLevel& lv : levels) {
    w.i32(static_cast<std::int32_t>(lv.pool()));
    for (std::size_t i = 0; i < lv.pool(); ++i) {
      w.i32(lv.anchor[i]);
      w.f32(lv.delta[i].x);
      w.f32(lv.delta[i].y);
    }
    w.i32(static_cast<std::int32_t>(lv.trees()));
    w.i32(lv.depth);
    for (const ErtSplit& sp : lv.splits) {
      w.i32(sp.a);
      w.i32(sp.b);
      w.f32(sp.thresh);
    }
    w.f32(lv.leaf_scale);
    if (version >= 9) {
      w.i32(lv.components);
      for (float b : lv.basis) {
        w.f32(b);
      }
    } else if (lv.components > 0) {
      throw ConfigError("face alignment model: leaf bases need version 9");
    }
    for (std::int16_t q : lv.leaves) w.i16(q);
  }
}
// One tree level's feature pixels (anchors < `anchors`), splits and leaves (leaf_values
// numbers each) against one another; `bad` throws, its message starting with `at`.
template <class Bad>
void check_level(const ErtLevel& lv, std::size_t anchors, std::size_t leaf_values,
                 const std::string& at, const Bad& bad) {
  if (lv.depth < 1 || lv.depth > 8) bad(at + "depth not 1..8");
  const std::size_t per = (std::size_t{1} << lv.depth) - 1;
  if (lv.pool() < 2 || lv.pool() > 4096 || lv.delta.size() != lv.pool()) bad(at + "feature pixels");
  if (lv.components < 0 || static_cast<std::size_t>(lv.components) >= leaf_values ||
      lv.basis.size() != static_cast<std::size_t>(lv.components) * leaf_values) {
    bad(at + "leaf basis size");
  }
  for (float b : lv.basis) {
    if (!std::isfinite(b)) {
      bad(at + "non-finite leaf basis");
    }
  }
  if (lv.splits.empty() || lv.splits.size() % per != 0 ||
      lv.leaves.size() != lv.trees() * (per + 1) * lv.leaf_length(leaf_values))
    bad(at + "splits and leaves differ in number");
  for (std::size_t i = 0; i < lv.pool(); ++i)
    if (lv.anchor[i] >= anchors || !std::isfinite(lv.delta[i].x) || !std::isfinite(lv.delta[i].y))
      bad(at + "bad feature pixel");
  for (const ErtSplit& sp : lv.splits)
    if (sp.a >= lv.pool() || sp.b >= lv.pool() || !std::isfinite(sp.thresh)) bad(at + "bad split");
  if (!(std::isfinite(lv.leaf_scale) && lv.leaf_scale > 0)) bad(at + "leaf scale not positive");
}

// A tree cascade of N points (the 68-point trees or the lip trees): its mean shape, and per
// level the feature pixels, splits and leaves against one another; `bad` throws.
template <std::size_t N, class Bad>
void check_cascade(const std::vector<ErtLevel>& levels, const std::array<PointF, N>& mean,
                   const std::string& name, const Bad& bad) {
  double mx = 0, my = 0, spread = 0;
  for (const PointF& p : mean) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) bad("non-finite " + name + " mean shape");
    mx += p.x / N, my += p.y / N;
  }
  for (const PointF& p : mean) spread += (p.x - mx) * (p.x - mx) + (p.y - my) * (p.y - my);
  if (!levels.empty() && !(spread > 1e-12 && spread < 1e6))
    bad("degenerate " + name + " mean shape");
  for (std::size_t l = 0; l < levels.size(); ++l)
    check_level(levels[l], N, 2 * N, name + " level " + std::to_string(l + 1) + ": ", bad);
}
}  // namespace

std::vector<std::byte> AlignModel::serialize(int version) const {
  static_assert(kVersion == 9, "serialize()'s default version");
  if (version != 8 && version != static_cast<int>(kVersion)) {
    throw ConfigError("face alignment model: cannot write version " + std::to_string(version) +
                      " (8 or 9)");
  }
  Writer w;
  w.i32(0x4C41414D);  // "MAAL"
  w.i32(version);
  w.spec(face_spec);
  w.f32(window_scale);
  w.f32(init_dx);
  w.f32(init_dy);
  w.f32(init_side);
  for (const PointF& p : mean_shape) w.f32(p.x), w.f32(p.y);
  w.spec(local_spec);
  w.f32(local_scale);
  w.i32(static_cast<std::int32_t>(local_points.size()));
  for (int k : local_points) w.i32(k);
  w.i32(static_cast<std::int32_t>(stages.size()));
  for (std::size_t k = 0; k < stages.size(); ++k) {
    w.i32(k < stage_local.size() ? stage_local[k] : 0);
    w.map(stages[k]);
  }
  w.i32(face_parts);
  w.spec(part_spec);
  w.f32(part_scale);
  w.map(face);
  w.f32(face_threshold);
  w.spec(mouth_spec);
  w.f32(mouth_scale);
  w.i32(open_shape);  // version 4
  w.map(open);
  w.f32(open_threshold);
  // Version 3: the tree cascade (leaves as int16 with one scale per level).
  w.i32(static_cast<std::int32_t>(ert.size()));
  if (!ert.empty())
    for (const PointF& p : ert_mean) w.f32(p.x), w.f32(p.y);
  write_levels(w, ert, version);
  // Version 5: the scan gate (0 = none).
  w.i32(static_cast<std::int32_t>(scan_gate.size()));
  for (std::size_t k = 0; k < scan_gate.size(); ++k) {
    w.map(scan_gate[k]);
    w.f32(k < scan_gate_threshold.size() ? scan_gate_threshold[k] : 0.0);
  }
  // Version 6: the opening regressor (0 = none).
  w.i32(has_opening() ? 1 : 0);
  if (has_opening()) {
    w.spec(opening_spec);
    w.f32(opening_scale);
    w.map(opening);
  }
  // Version 7: the lip trees (0 levels = none).
  w.i32(static_cast<std::int32_t>(lips.size()));
  if (!lips.empty()) {
    w.f32(lip_scale);
    for (const PointF& p : lip_mean) {
      w.f32(p.x), w.f32(p.y);
    }
    write_levels(w, lips, version);
  }
  // Version 8: the opening trees (0 = none).
  w.i32(has_opening_trees() ? 1 : 0);
  if (has_opening_trees()) {
    write_levels(w, {opening_trees}, version);
    w.f32(opening_tree_raise);
  }
  return std::move(w.bytes);
}

namespace {
AlignModel read_model(Reader& r);
}  // namespace

AlignModel AlignModel::parse(std::span<const std::byte> bytes) {
  Reader r(bytes);
  return read_model(r);
}

AlignModel AlignModel::parse_static(std::span<const std::byte> bytes) {
  Reader r(bytes);
  r.borrow();
  return read_model(r);
}

namespace {
AlignModel read_model(Reader& r) {
  if (r.i32("magic") != 0x4C41414D) Reader::fail("not a mealassist model (bad magic)");
  const auto version = r.i32("version");
  if (version < 3 || version > static_cast<std::int32_t>(kVersion))
    Reader::fail("version " + std::to_string(version) + ", this program reads versions 3 to " +
                 std::to_string(kVersion));
  AlignModel m;
  m.face_spec = r.spec("face descriptor");
  m.window_scale = r.f32("window_scale");
  m.init_dx = r.f32("init_dx");
  m.init_dy = r.f32("init_dy");
  m.init_side = r.f32("init_side");
  if (!(m.window_scale > 0 && m.init_side > 0)) Reader::fail("window scales must be positive");
  for (PointF& p : m.mean_shape) p.x = r.f32("mean shape"), p.y = r.f32("mean shape");
  m.local_spec = r.spec("local descriptor");
  m.local_scale = r.f32("local_scale");
  if (!(m.local_scale > 0)) Reader::fail("local_scale must be positive");
  const auto np = r.i32("local point count");
  if (np < 0 || np > kShapePoints) Reader::fail("local point count is not 0..68");
  for (int k = 0; k < np; ++k) {
    const auto idx = r.i32("local point");
    if (idx < 0 || idx >= kShapePoints)
      Reader::fail("local point index " + std::to_string(idx) + " is not 0..67");
    m.local_points.push_back(idx);
  }
  const auto n = r.i32("stage count");
  if (n < 0 || n > 16) Reader::fail("stage count " + std::to_string(n) + " is not 0..16");
  const int len = m.face_spec.length();
  for (int k = 0; k < n; ++k) {
    const auto kind = r.i32("stage kind");
    if (kind != 0 && kind != 1)
      Reader::fail("stage kind " + std::to_string(kind) + " is not 0 or 1");
    if (kind == 1 && np == 0) Reader::fail("a local stage without local points");
    m.stage_local.push_back(static_cast<std::uint8_t>(kind));
    const int in = kind ? m.local_spec.length() * np : len;
    m.stages.push_back(r.map("stage", in + 1, 2 * kShapePoints));
  }
  m.face_parts = r.i32("face parts");
  if (m.face_parts != 0 && m.face_parts != 1)
    Reader::fail("face parts " + std::to_string(m.face_parts) + " is not 0 or 1");
  m.part_spec = r.spec("part descriptor");
  m.part_scale = r.f32("part_scale");
  if (!(m.part_scale > 0 && m.part_scale < 10)) Reader::fail("part_scale must be in (0, 10)");
  m.face = r.map("face score", face_input_length(m) + 1, 1);
  m.face_threshold = r.f32("face threshold");
  m.mouth_spec = r.spec("mouth descriptor");
  m.mouth_scale = r.f32("mouth_scale");
  if (!(m.mouth_scale > 0)) Reader::fail("mouth_scale must be positive");
  if (version >= 4) {
    m.open_shape = r.i32("open shape");
    if (m.open_shape != 0 && m.open_shape != 1)
      Reader::fail("open shape " + std::to_string(m.open_shape) + " is not 0 or 1");
  }
  m.open = r.map("open score", open_input_length(m) + 1, 1);
  m.open_threshold = r.f32("open threshold");
  read_trees(r, m, version);
  if (version >= 5) {
    const auto gates = r.i32("scan gate count");
    if (gates < 0 || gates > static_cast<std::int32_t>(m.global_stages()))
      Reader::fail("scan gate count " + std::to_string(gates) + " is not 0.." +
                   std::to_string(m.global_stages()) + " (the global stages)");
    for (int k = 0; k < gates; ++k) {
      m.scan_gate.push_back(
          r.map("scan gate", stage_input_length(m, static_cast<std::size_t>(k)) + 1, 1));
      m.scan_gate_threshold.push_back(r.f32("scan gate threshold"));
    }
  }
  if (version >= 6) {
    const auto has = r.i32("opening regressor count");
    if (has != 0 && has != 1)
      Reader::fail("opening regressor count " + std::to_string(has) + " is not 0 or 1");
    if (has == 1) {
      m.opening_spec = r.spec("opening descriptor");
      m.opening_scale = r.f32("opening_scale");
      if (!(m.opening_scale > 0 && m.opening_scale < 10))
        Reader::fail("opening_scale must be in (0, 10)");
      m.opening = r.map("opening regressor", opening_input_length(m) + 1, 1);
    }
  }
  if (version >= 7) {
    read_lips(r, m, version);
  }
  if (version >= 8) {
    read_opening_trees(r, m, version);
  }
  if (!r.done()) Reader::fail("trailing bytes after the model");
  m.check();
  return m;
}
}  // namespace

void AlignModel::check() const {
  auto bad = [](const std::string& why) { throw ConfigError("face alignment model: " + why); };
  auto spec_ok = [](const HogSpec& h) {
    return h.patch >= 4 && h.patch <= kMaxPatch && h.cell >= 1 && h.patch % h.cell == 0 &&
           h.patch / h.cell <= kMaxPatch / 2 && h.bins >= 2 && h.bins <= 36;
  };
  if (!spec_ok(face_spec) || !spec_ok(mouth_spec) || !spec_ok(local_spec))
    bad("impossible descriptor layout");
  if (!(std::isfinite(window_scale) && window_scale > 0 && std::isfinite(init_side) &&
        init_side > 0 && std::isfinite(init_dx) && std::isfinite(init_dy) &&
        std::isfinite(mouth_scale) && mouth_scale > 0 && std::isfinite(local_scale) &&
        local_scale > 0 && std::isfinite(face_threshold) && std::isfinite(open_threshold)))
    bad("non-finite or non-positive scale / threshold");
  for (const PointF& p : mean_shape)
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) bad("non-finite mean shape");
  for (int k : local_points)
    if (k < 0 || k >= kShapePoints) bad("local point index out of 0..67");
  if (stage_local.size() != stages.size()) bad("stage kinds and stages differ in number");
  auto map_ok = [](const LinearMap& m, int rows, int cols) {
    return m.rows == rows && m.cols == cols &&
           m.w.size() == static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
  };
  for (std::size_t k = 0; k < stages.size(); ++k) {
    if (stage_local[k] && local_points.empty()) bad("a local stage without local points");
    if (!map_ok(stages[k], stage_input_length(*this, k) + 1, 2 * kShapePoints))
      bad("stage " + std::to_string(k + 1) + " has the wrong size for its descriptor");
  }
  if (face_parts != 0 && face_parts != 1) bad("face_parts is not 0 or 1");
  if (!spec_ok(part_spec) || !(std::isfinite(part_scale) && part_scale > 0 && part_scale < 10))
    bad("impossible part descriptor");
  if (!map_ok(face, face_input_length(*this) + 1, 1)) bad("face score has the wrong size");
  check_cascade(ert, ert_mean, "tree", bad);
  check_cascade(lips, lip_mean, "lip tree", bad);
  if (has_lips() && !(std::isfinite(lip_scale) && lip_scale > 0 && lip_scale < 10)) {
    bad("lip_scale not in (0, 10)");
  }
  if (open_shape != 0 && open_shape != 1) bad("open_shape is not 0 or 1");
  if (!map_ok(open, open_input_length(*this) + 1, 1)) bad("open score has the wrong size");
  if (has_opening() &&
      (!spec_ok(opening_spec) || !(std::isfinite(opening_scale) && opening_scale > 0) ||
       !map_ok(opening, opening_input_length(*this) + 1, 1)))
    bad("opening regressor has the wrong size or layout");
  if (has_opening_trees()) {
    check_level(opening_trees, kOpeningAnchors, 1, "opening trees: ", bad);
    if (!(opening_tree_raise >= 0 && opening_tree_raise <= 1)) {
      bad("opening_tree_raise not in 0..1");
    }
  }
  if (scan_gate.size() > global_stages() || scan_gate_threshold.size() != scan_gate.size())
    bad("more scan gates than global stages, or gates and thresholds differ in number");
  for (std::size_t k = 0; k < scan_gate.size(); ++k) {
    if (!map_ok(scan_gate[k], stage_input_length(*this, k) + 1, 1))
      bad("scan gate " + std::to_string(k + 1) + " has the wrong size for its stage's input");
    if (!std::isfinite(scan_gate_threshold[k])) bad("non-finite scan gate threshold");
  }
}

}  // namespace mealassist::vision
