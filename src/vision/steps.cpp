#include "vision/steps.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <numeric>

namespace mealassist::vision::detail {

namespace {
int to_1e4(double v) { return static_cast<int>(std::lround(v * 10000.0)); }

inline const std::uint8_t* px(const RgbView& img, int x, int y) noexcept {
  return img.row(y) + 3 * static_cast<std::size_t>(x);
}
}  // namespace

CompiledSkin::CompiledSkin(const SkinRule& s)
    : r_max(s.r_max),
      g_max(s.g_max),
      b_max(s.b_max),
      rg_min(s.rg_min),
      gb_min(s.gb_min),
      sum_min(s.sum_min),
      rb_1e4(to_1e4(s.rb_factor)),
      r_lo(to_1e4(s.r_lo)),
      r_hi(to_1e4(s.r_hi)),
      g_lo(to_1e4(s.g_lo)),
      g_hi(to_1e4(s.g_hi)),
      b_lo(to_1e4(s.b_lo)),
      b_hi(to_1e4(s.b_hi)) {
  auto frac = [](int v1e4) {
    const int g = std::gcd(v1e4, 10000);
    return Frac{v1e4 / g, 10000 / g};
  };
  rb = frac(rb_1e4);
  rlo = frac(r_lo);
  rhi = frac(r_hi);
  glo = frac(g_lo);
  ghi = frac(g_hi);
  blo = frac(b_lo);
  bhi = frac(b_hi);
  // den * channel (<= 255) and num * (R+G+B) (<= 765) must stay below 65536; rb: both sides
  // multiply one channel.
  bool ok = rb.num * 255 < 65536 && rb.den * 255 < 65536;
  for (const Frac& f : {rlo, rhi, glo, ghi, blo, bhi})
    ok = ok && f.den * 255 < 65536 && f.num * 765 < 65536;
  ok = ok && sum_min >= 0 && sum_min <= 766 && r_max <= 256 && g_max <= 256 && b_max <= 256 &&
       r_max >= 0 && g_max >= 0 && b_max >= 0 && rg_min > -256 && rg_min < 256 && gb_min > -256 &&
       gb_min < 256;
  fits16 = ok;
}

int block_size_for(int width, int block_px_at_640) noexcept {
  const long b = std::lround(static_cast<double>(block_px_at_640) * width / 640.0);
  return static_cast<int>(std::max(4L, b));
}

double exposure_gain(const RgbView& img, int block_px, double target) noexcept {
  // 95th percentile of R over the mosaic's own sample points (the same points as step 2).
  const int cols = img.width / block_px, rows = img.height / block_px, step = block_px / 4;
  const int ri = channels_of(img.order).r;
  int hist[256] = {};
  int n = 0;
  for (int y = 0; y < rows * block_px; y += step) {
    const std::uint8_t* p = img.row(y) + ri;
    for (int x = 0; x < cols * block_px; x += step, ++n) ++hist[p[3 * x]];
  }
  int p95 = 0;
  for (int acc = 0; p95 < 255; ++p95) {
    acc += hist[p95];
    if (acc * 20 >= n * 19) break;
  }
  return p95 > target ? target / p95 : 1.0;
}

CompiledSkin CompiledSkin::scaled_for_gain(double gain) const noexcept {
  CompiledSkin c = *this;
  if (!(gain > 0.0) || gain >= 1.0) return c;
  auto up = [gain](int limit) {
    return static_cast<int>(std::min(256.0, std::ceil(limit / gain - 1e-9)));
  };
  auto margin = [gain](int m) { return static_cast<int>(std::floor(m / gain + 1e-9)); };
  c.r_max = up(r_max);
  c.g_max = up(g_max);
  c.b_max = up(b_max);
  c.rg_min = std::clamp(margin(rg_min), -255, 255);
  c.gb_min = std::clamp(margin(gb_min), -255, 255);
  return c;
}

int mosaic_sum_quantile(const RgbView& img, int block_px, double q) noexcept {
  const int cols = img.width / block_px, rows = img.height / block_px, step = block_px / 4;
  int hist[766] = {};
  int n = 0;
  for (int y = 0; y < rows * block_px; y += step) {
    const std::uint8_t* p = img.row(y);
    for (int x = 0; x < cols * block_px; x += step, ++n)
      ++hist[p[3 * x] + p[3 * x + 1] + p[3 * x + 2]];
  }
  if (n == 0) return 0;
  const double need = q * n;
  int acc = 0;
  for (int v = 0; v < 766; ++v) {
    acc += hist[v];
    if (acc >= need && acc > 0) return v;
  }
  return 765;
}

BlockSums block_sums(const RgbView& img, int bx, int by, int block_px) noexcept {
  const Channels c = channels_of(img.order);
  BlockSums s;
  const int step = block_px / 4;
  for (int j = 0; j < 4; ++j) {
    const int y = by * block_px + j * step;
    for (int i = 0; i < 4; ++i) {
      const std::uint8_t* p = px(img, bx * block_px + i * step, y);
      s.r += p[c.r];
      s.g += p[c.g];
      s.b += p[c.b];
    }
  }
  return s;
}

int mosaic_skin(const RgbView& img, const CompiledSkin& skin, int block_px, int cols, int rows,
                std::span<std::uint8_t> out) noexcept {
  int count = 0;
  for (int by = 0; by < rows; ++by)
    for (int bx = 0; bx < cols; ++bx) {
      const BlockSums s = block_sums(img, bx, by, block_px);
      const bool k = skin.test_sum(s.r, s.g, s.b, 16);
      out[static_cast<std::size_t>(by * cols + bx)] = k ? 1 : 0;
      count += k ? 1 : 0;
    }
  return count;
}

void smooth3x3(std::span<const std::uint8_t> g, int cols, int rows, int min_count,
               std::span<std::uint8_t> out) noexcept {
  // Separable 3x3 box sum: horizontal sums of three rows, added vertically. Rows of up to
  // 1024 blocks (a 40960-px-wide image at 16 px) use the stack; wider grids fall back.
  constexpr int kMaxCols = 1024;
  if (cols > kMaxCols) {
    for (int y = 0; y < rows; ++y)
      for (int x = 0; x < cols; ++x) {
        int sum = 0;
        for (int yy = std::max(0, y - 1); yy <= std::min(rows - 1, y + 1); ++yy)
          for (int xx = std::max(0, x - 1); xx <= std::min(cols - 1, x + 1); ++xx)
            sum += g[static_cast<std::size_t>(yy * cols + xx)];
        out[static_cast<std::size_t>(y * cols + x)] = sum >= min_count ? 1 : 0;
      }
    return;
  }
  std::uint8_t h[3][kMaxCols];
  auto hsum = [&](int y, std::uint8_t* dst) {
    const std::uint8_t* r = g.data() + static_cast<std::size_t>(y) * cols;
    for (int x = 0; x < cols; ++x)
      dst[x] =
          static_cast<std::uint8_t>(r[x] + (x > 0 ? r[x - 1] : 0) + (x + 1 < cols ? r[x + 1] : 0));
  };
  std::uint8_t zero[kMaxCols] = {};
  for (int y = 0; y < rows; ++y) {
    if (y == 0) hsum(0, h[0]);
    if (y + 1 < rows) hsum(y + 1, h[(y + 1) % 3]);
    const std::uint8_t* up = y > 0 ? h[(y + 2) % 3] : zero;
    const std::uint8_t* mid = h[y % 3];
    const std::uint8_t* dn = y + 1 < rows ? h[(y + 1) % 3] : zero;
    std::uint8_t* o = out.data() + static_cast<std::size_t>(y) * cols;
    for (int x = 0; x < cols; ++x) o[x] = up[x] + mid[x] + dn[x] >= min_count ? 1 : 0;
  }
}

Blob largest_component(std::span<const std::uint8_t> mask, int cols, int rows,
                       std::span<std::int32_t> labels, std::span<std::int32_t> stack) noexcept {
  Blob best;
  largest_components(mask, cols, rows, labels, stack, std::span<Blob>(&best, 1));
  return best;
}

// Not inlined into largest_component: GCC 12 then misreads the one-slot insertion as out of
// bounds (-Warray-bounds).
[[gnu::noinline]] int largest_components(std::span<const std::uint8_t> mask, int cols, int rows,
                                         std::span<std::int32_t> labels,
                                         std::span<std::int32_t> stack,
                                         std::span<Blob> out) noexcept {
  const int n = cols * rows;
  std::fill(labels.begin(), labels.begin() + n, 0);
  const int cap = static_cast<int>(out.size());
  int kept = 0;
  for (int i = 0; i < cap; ++i) out[static_cast<std::size_t>(i)] = Blob{};
  int next = 0;
  for (int start = 0; start < n; ++start) {
    if (!mask[static_cast<std::size_t>(start)] || labels[static_cast<std::size_t>(start)]) continue;
    ++next;
    Blob b;
    b.x0 = cols;
    b.y0 = rows;
    int top = 0;
    stack[0] = start;
    labels[static_cast<std::size_t>(start)] = next;
    ++top;
    while (top > 0) {
      const int i = stack[static_cast<std::size_t>(--top)];
      const int x = i % cols, y = i / cols;
      ++b.area;
      b.sum_x += x;
      b.sum_y += y;
      b.x0 = std::min(b.x0, x);
      b.x1 = std::max(b.x1, x);
      b.y0 = std::min(b.y0, y);
      b.y1 = std::max(b.y1, y);
      for (int dy = -1; dy <= 1; ++dy) {
        const int yy = y + dy;
        if (yy < 0 || yy >= rows) continue;
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = x + dx;
          if (xx < 0 || xx >= cols) continue;
          const int j = yy * cols + xx;
          if (mask[static_cast<std::size_t>(j)] && !labels[static_cast<std::size_t>(j)]) {
            labels[static_cast<std::size_t>(j)] = next;
            stack[static_cast<std::size_t>(top++)] = j;
          }
        }
      }
    }
    b.touches_border = b.x0 == 0 || b.y0 == 0 || b.x1 == cols - 1 || b.y1 == rows - 1;
    // Insert into the sorted top list (strictly larger moves ahead: ties keep scan order).
    int pos = kept;
    while (pos > 0 && b.area > out[static_cast<std::size_t>(pos - 1)].area) --pos;
    if (pos >= cap) continue;
    for (int j = std::min(kept, cap - 1); j > pos; --j)
      out[static_cast<std::size_t>(j)] = out[static_cast<std::size_t>(j - 1)];
    out[static_cast<std::size_t>(pos)] = b;
    kept = std::min(kept + 1, cap);
  }
  return kept;
}

namespace {
int quantile_of(const int* hist, int n, double q) noexcept {
  if (n == 0) return 0;
  const double need = q * n;
  int acc = 0;
  for (int v = 0; v < 256; ++v) {
    acc += hist[v];
    if (acc >= need && acc > 0) return v;
  }
  return 255;
}
}  // namespace

int quantile_r(const RgbView& img, RectI rect, double q, int step) noexcept {
  int hist[256] = {};
  int n = 0;
  const int ri = channels_of(img.order).r;
  for (int y = 0; y < rect.height; y += step) {
    const std::uint8_t* p = px(img, rect.x, rect.y + y) + ri;
    for (int x = 0; x < rect.width; x += step, ++n) ++hist[p[3 * x]];
  }
  return quantile_of(hist, n, q);
}

int quantile_r_rotated(const RgbView& img, const RotatedRectF& r, int cols, int rows,
                       double q) noexcept {
  int hist[256] = {};
  int n = 0;
  const int ri = channels_of(img.order).r;
  const double ca = std::cos(r.angle_rad), sa = std::sin(r.angle_rad);
  for (int v = 0; v < rows; ++v) {
    const double lv = v + 0.5 - rows / 2.0;
    for (int u = 0; u < cols; ++u) {
      const double lu = u + 0.5 - cols / 2.0;
      const long x = static_cast<long>(std::floor(r.centre.x + lu * ca - lv * sa + 0.5));
      const long y = static_cast<long>(std::floor(r.centre.y + lu * sa + lv * ca + 0.5));
      if (x < 0 || y < 0 || x >= img.width || y >= img.height) continue;
      const int val = px(img, static_cast<int>(x), static_cast<int>(y))[ri];
      ++hist[val];
      ++n;
    }
  }
  return quantile_of(hist, n, q);
}

RectI face_rectangle(double cx, double cy, double area_px, double aw, double ah, int img_w,
                     int img_h) noexcept {
  if (!(area_px > 0.0)) return {};
  const double k = std::sqrt(area_px / (aw * ah));
  const double w = aw * k, h = ah * k;
  int x0 = static_cast<int>(std::lround(cx - w / 2.0));
  int y0 = static_cast<int>(std::lround(cy - h / 2.0));
  int x1 = static_cast<int>(std::lround(cx + w / 2.0));  // exclusive
  int y1 = static_cast<int>(std::lround(cy + h / 2.0));
  x0 = std::clamp(x0, 0, img_w);
  x1 = std::clamp(x1, 0, img_w);
  y0 = std::clamp(y0, 0, img_h);
  y1 = std::clamp(y1, 0, img_h);
  if (x1 <= x0 || y1 <= y0) return {};
  return {x0, y0, x1 - x0, y1 - y0};
}

namespace {

// Hot row kernels. Each is compiled twice, for the baseline ISA and for AVX2 (picked at run
// time on x86-64), from the same source: the compiler vectorises them; results are identical.
#if defined(__x86_64__) && defined(__GNUC__)
#define MEALASSIST_HAVE_AVX2_PATH 1
#include <immintrin.h>
#define MA_AVX2 __attribute__((target("avx2")))
// 0 portable, 1 AVX2, 2 AVX-512BW: what the CPU has, capped by limit_simd().
int simd_cap() noexcept {
  static const int cap = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512bw") ? 2 : __builtin_cpu_supports("avx2") ? 1 : 0;
  }();
  return cap;
}
std::atomic<int> g_simd_limit{2};
int simd_level() noexcept {
  return std::min(simd_cap(), g_simd_limit.load(std::memory_order_relaxed));
}
bool cpu_has_avx2() noexcept { return simd_level() >= 1; }
#else
#define MEALASSIST_HAVE_AVX2_PATH 0
#endif

// Skin rule on one row; writes the mask, returns the count and sum of x of skin pixels.
template <int RI, int GI, int BI>
[[gnu::always_inline]] inline void skin_row_body(const std::uint8_t* p, int w,
                                                 const CompiledSkin& skin, std::uint8_t* m,
                                                 int& cnt, long& sx) noexcept {
  int c = 0;
  long x_sum = 0;
  for (int x = 0; x < w; ++x) {
    const int r = p[3 * x + RI], g = p[3 * x + GI], b = p[3 * x + BI];
    const int k = skin.test_sum(r, g, b, 1);
    m[x] = static_cast<std::uint8_t>(k);
    c += k;
    x_sum += k * x;
  }
  cnt = c;
  sx = x_sum;
}
[[gnu::always_inline]] inline void dark_row_body(const std::uint8_t* p, int w, int t,
                                                 std::uint8_t* m) noexcept {
  for (int x = 0; x < w; ++x) m[x] = p[3 * x] < t ? 1 : 0;
}

void skin_row_bgr(const std::uint8_t* p, int w, const CompiledSkin& s, std::uint8_t* m, int& c,
                  long& sx) noexcept {
  skin_row_body<2, 1, 0>(p, w, s, m, c, sx);
}
void skin_row_rgb(const std::uint8_t* p, int w, const CompiledSkin& s, std::uint8_t* m, int& c,
                  long& sx) noexcept {
  skin_row_body<0, 1, 2>(p, w, s, m, c, sx);
}
void dark_row(const std::uint8_t* p, int w, int t, std::uint8_t* m) noexcept {
  dark_row_body(p, w, t, m);
}
#if MEALASSIST_HAVE_AVX2_PATH
// Hand-written AVX2 kernel for rules that fit 16 bits (the thesis's does): 16 pixels per step,
// deinterleaved with pshufb, every condition as a saturating difference that is > 0 when it
// holds, all combined with min (> 0 only when every condition holds). Exact: the same
// integer inequalities as CompiledSkin::test.
struct Shuffles {
  alignas(16) std::int8_t m[3][3][16];  // [channel][chunk][output byte]
};
constexpr Shuffles make_shuffles() {
  Shuffles s{};
  for (int ch = 0; ch < 3; ++ch)
    for (int chunk = 0; chunk < 3; ++chunk)
      for (int j = 0; j < 16; ++j) {
        const int byte = 3 * j + ch;
        s.m[ch][chunk][j] = static_cast<std::int8_t>(byte / 16 == chunk ? byte % 16 : -128);
      }
  return s;
}
constexpr Shuffles kShuffles = make_shuffles();

MA_AVX2 inline __m256i deint_avx2(const __m128i* sh, int ch, __m128i c0, __m128i c1,
                                  __m128i c2) noexcept {
  const __m128i a = _mm_shuffle_epi8(c0, _mm_load_si128(sh + ch * 3 + 0));
  const __m128i b = _mm_shuffle_epi8(c1, _mm_load_si128(sh + ch * 3 + 1));
  const __m128i c = _mm_shuffle_epi8(c2, _mm_load_si128(sh + ch * 3 + 2));
  return _mm256_cvtepu8_epi16(_mm_or_si128(_mm_or_si128(a, b), c));
}
MA_AVX2 inline __m256i k16(int v) noexcept { return _mm256_set1_epi16(static_cast<short>(v)); }

MA_AVX2 void skin_row16_avx2(const std::uint8_t* p, int w, const CompiledSkin& s, int ri, int bi,
                             std::uint8_t* m, int& cnt, long& sx) noexcept {
  const __m128i* sh = reinterpret_cast<const __m128i*>(kShuffles.m);
  const __m256i rmax = k16(s.r_max), gmax = k16(s.g_max), bmax = k16(s.b_max);
  const __m256i smin = k16(s.sum_min), one_s = k16(1);
  const __m256i K = k16(256), rgk = k16(256 + s.rg_min), gbk = k16(256 + s.gb_min);
  const __m256i rbn = k16(s.rb.num), rbd = k16(s.rb.den);
  const __m256i rlon = k16(s.rlo.num), rlod = k16(s.rlo.den), rhin = k16(s.rhi.num),
                rhid = k16(s.rhi.den);
  const __m256i glon = k16(s.glo.num), glod = k16(s.glo.den), ghin = k16(s.ghi.num),
                ghid = k16(s.ghi.den);
  const __m256i blon = k16(s.blo.num), blod = k16(s.blo.den), bhin = k16(s.bhi.num),
                bhid = k16(s.bhi.den);
  const __m256i zero = _mm256_setzero_si256(), one = k16(1);
  const __m256i lane = _mm256_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  __m256i acc_x = zero, acc_n = zero;
  int x = 0;
  for (; x + 16 <= w; x += 16) {
    const __m128i c0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 3 * x));
    const __m128i c1 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 3 * x + 16));
    const __m128i c2 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 3 * x + 32));
    const __m256i r = deint_avx2(sh, ri, c0, c1, c2), g = deint_avx2(sh, 1, c0, c1, c2),
                  b = deint_avx2(sh, bi, c0, c1, c2);
    const __m256i sum = _mm256_add_epi16(_mm256_add_epi16(r, g), b);
    __m256i v = _mm256_subs_epu16(rmax, r);
    v = _mm256_min_epu16(v, _mm256_subs_epu16(_mm256_add_epi16(sum, one_s), smin));  // sum >= min
    v = _mm256_min_epu16(v, _mm256_subs_epu16(gmax, g));
    v = _mm256_min_epu16(v, _mm256_subs_epu16(bmax, b));
    v = _mm256_min_epu16(v, _mm256_subs_epu16(_mm256_add_epi16(r, K), _mm256_add_epi16(g, rgk)));
    v = _mm256_min_epu16(v, _mm256_subs_epu16(_mm256_add_epi16(g, K), _mm256_add_epi16(b, gbk)));
    v = _mm256_min_epu16(v,
                         _mm256_subs_epu16(_mm256_mullo_epi16(r, rbd), _mm256_mullo_epi16(b, rbn)));
    v = _mm256_min_epu16(
        v, _mm256_subs_epu16(_mm256_mullo_epi16(r, rlod), _mm256_mullo_epi16(sum, rlon)));
    v = _mm256_min_epu16(
        v, _mm256_subs_epu16(_mm256_mullo_epi16(sum, rhin), _mm256_mullo_epi16(r, rhid)));
    v = _mm256_min_epu16(
        v, _mm256_subs_epu16(_mm256_mullo_epi16(g, glod), _mm256_mullo_epi16(sum, glon)));
    v = _mm256_min_epu16(
        v, _mm256_subs_epu16(_mm256_mullo_epi16(sum, ghin), _mm256_mullo_epi16(g, ghid)));
    v = _mm256_min_epu16(
        v, _mm256_subs_epu16(_mm256_mullo_epi16(b, blod), _mm256_mullo_epi16(sum, blon)));
    v = _mm256_min_epu16(
        v, _mm256_subs_epu16(_mm256_mullo_epi16(sum, bhin), _mm256_mullo_epi16(b, bhid)));
    const __m256i k = _mm256_andnot_si256(_mm256_cmpeq_epi16(v, zero), one);  // 1 = skin
    const __m128i bytes =
        _mm_packus_epi16(_mm256_castsi256_si128(k), _mm256_extracti128_si256(k, 1));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(m + x), bytes);
    acc_n = _mm256_add_epi16(acc_n, k);
    acc_x = _mm256_add_epi32(acc_x, _mm256_madd_epi16(k, _mm256_add_epi16(lane, k16(x))));
  }
  alignas(32) std::int32_t xs[8];
  alignas(32) std::uint16_t ns[16];
  _mm256_store_si256(reinterpret_cast<__m256i*>(xs), acc_x);
  _mm256_store_si256(reinterpret_cast<__m256i*>(ns), acc_n);
  long total_x = 0;
  int total_n = 0;
  for (int i = 0; i < 8; ++i) total_x += xs[i];
  for (int i = 0; i < 16; ++i) total_n += ns[i];
  for (; x < w; ++x) {
    const int k = s.test(p[3 * x + ri], p[3 * x + 1], p[3 * x + bi]);
    m[x] = static_cast<std::uint8_t>(k);
    total_n += k;
    total_x += k * x;
  }
  cnt = total_n;
  sx = total_x;
}

// The same kernel 32 pixels wide for AVX-512BW CPUs. (GCC 12's own AVX-512 headers trip its
// uninitialized-value warnings through _mm256_undefined_si256(); silence them here only.)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#define MA_AVX512 __attribute__((target("avx512f,avx512bw")))
MA_AVX512 inline __m512i k16x32(int v) noexcept { return _mm512_set1_epi16(static_cast<short>(v)); }
MA_AVX512 inline __m512i deint_avx512(const __m128i* sh, int ch, const std::uint8_t* p) noexcept {
  const __m128i* s0 = sh + ch * 3;
  const __m128i lo = _mm_or_si128(
      _mm_or_si128(_mm_shuffle_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p)),
                                    _mm_load_si128(s0)),
                   _mm_shuffle_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 16)),
                                    _mm_load_si128(s0 + 1))),
      _mm_shuffle_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 32)),
                       _mm_load_si128(s0 + 2)));
  const __m128i hi = _mm_or_si128(
      _mm_or_si128(_mm_shuffle_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 48)),
                                    _mm_load_si128(s0)),
                   _mm_shuffle_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 64)),
                                    _mm_load_si128(s0 + 1))),
      _mm_shuffle_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 80)),
                       _mm_load_si128(s0 + 2)));
  return _mm512_cvtepu8_epi16(_mm256_inserti128_si256(_mm256_castsi128_si256(lo), hi, 1));
}

MA_AVX512 void skin_row16_avx512(const std::uint8_t* p, int w, const CompiledSkin& s, int ri,
                                 int bi, std::uint8_t* m, int& cnt, long& sx) noexcept {
  const __m128i* sh = reinterpret_cast<const __m128i*>(kShuffles.m);
  const __m512i rmax = k16x32(s.r_max), gmax = k16x32(s.g_max), bmax = k16x32(s.b_max);
  const __m512i smin = k16x32(s.sum_min), one_s = k16x32(1);
  const __m512i K = k16x32(256), rgk = k16x32(256 + s.rg_min), gbk = k16x32(256 + s.gb_min);
  const __m512i rbn = k16x32(s.rb.num), rbd = k16x32(s.rb.den);
  const __m512i rlon = k16x32(s.rlo.num), rlod = k16x32(s.rlo.den), rhin = k16x32(s.rhi.num),
                rhid = k16x32(s.rhi.den);
  const __m512i glon = k16x32(s.glo.num), glod = k16x32(s.glo.den), ghin = k16x32(s.ghi.num),
                ghid = k16x32(s.ghi.den);
  const __m512i blon = k16x32(s.blo.num), blod = k16x32(s.blo.den), bhin = k16x32(s.bhi.num),
                bhid = k16x32(s.bhi.den);
  const __m512i one = k16x32(1);
  alignas(64) std::int16_t lanes[32];
  for (int i = 0; i < 32; ++i) lanes[i] = static_cast<std::int16_t>(i);
  const __m512i lane = _mm512_load_si512(lanes);
  __m512i acc_x = _mm512_setzero_si512();
  long total_n = 0;
  int x = 0;
  for (; x + 32 <= w; x += 32) {
    const std::uint8_t* q = p + 3 * x;
    const __m512i r = deint_avx512(sh, ri, q), g = deint_avx512(sh, 1, q),
                  b = deint_avx512(sh, bi, q);
    const __m512i sum = _mm512_add_epi16(_mm512_add_epi16(r, g), b);
    __m512i v = _mm512_subs_epu16(rmax, r);
    v = _mm512_min_epu16(v, _mm512_subs_epu16(_mm512_add_epi16(sum, one_s), smin));  // sum >= min
    v = _mm512_min_epu16(v, _mm512_subs_epu16(gmax, g));
    v = _mm512_min_epu16(v, _mm512_subs_epu16(bmax, b));
    v = _mm512_min_epu16(v, _mm512_subs_epu16(_mm512_add_epi16(r, K), _mm512_add_epi16(g, rgk)));
    v = _mm512_min_epu16(v, _mm512_subs_epu16(_mm512_add_epi16(g, K), _mm512_add_epi16(b, gbk)));
    v = _mm512_min_epu16(v,
                         _mm512_subs_epu16(_mm512_mullo_epi16(r, rbd), _mm512_mullo_epi16(b, rbn)));
    v = _mm512_min_epu16(
        v, _mm512_subs_epu16(_mm512_mullo_epi16(r, rlod), _mm512_mullo_epi16(sum, rlon)));
    v = _mm512_min_epu16(
        v, _mm512_subs_epu16(_mm512_mullo_epi16(sum, rhin), _mm512_mullo_epi16(r, rhid)));
    v = _mm512_min_epu16(
        v, _mm512_subs_epu16(_mm512_mullo_epi16(g, glod), _mm512_mullo_epi16(sum, glon)));
    v = _mm512_min_epu16(
        v, _mm512_subs_epu16(_mm512_mullo_epi16(sum, ghin), _mm512_mullo_epi16(g, ghid)));
    v = _mm512_min_epu16(
        v, _mm512_subs_epu16(_mm512_mullo_epi16(b, blod), _mm512_mullo_epi16(sum, blon)));
    v = _mm512_min_epu16(
        v, _mm512_subs_epu16(_mm512_mullo_epi16(sum, bhin), _mm512_mullo_epi16(b, bhid)));
    const __mmask32 skin = _mm512_test_epi16_mask(v, v);
    const __m512i k = _mm512_maskz_mov_epi16(skin, one);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(m + x), _mm512_cvtepi16_epi8(k));
    total_n += __builtin_popcount(skin);
    acc_x = _mm512_add_epi32(acc_x, _mm512_madd_epi16(k, _mm512_add_epi16(lane, k16x32(x))));
  }
  long total_x = _mm512_reduce_add_epi32(acc_x);
  for (; x < w; ++x) {
    const int k = s.test(p[3 * x + ri], p[3 * x + 1], p[3 * x + bi]);
    m[x] = static_cast<std::uint8_t>(k);
    total_n += k;
    total_x += k * x;
  }
  cnt = static_cast<int>(total_n);
  sx = total_x;
}
#pragma GCC diagnostic pop

MA_AVX2 void skin_row_bgr_avx2(const std::uint8_t* p, int w, const CompiledSkin& s, std::uint8_t* m,
                               int& c, long& sx) noexcept {
  skin_row_body<2, 1, 0>(p, w, s, m, c, sx);
}
MA_AVX2 void skin_row_rgb_avx2(const std::uint8_t* p, int w, const CompiledSkin& s, std::uint8_t* m,
                               int& c, long& sx) noexcept {
  skin_row_body<0, 1, 2>(p, w, s, m, c, sx);
}
MA_AVX2 void dark_row_avx2(const std::uint8_t* p, int w, int t, std::uint8_t* m) noexcept {
  dark_row_body(p, w, t, m);
}
#endif

void skin_row_any(const RgbView& img, int x0, int y, int w, const CompiledSkin& skin,
                  std::uint8_t* m, int& cnt, long& sx) noexcept {
  const std::uint8_t* p = px(img, x0, y);
  const bool bgr = img.order == ChannelOrder::bgr;
#if MEALASSIST_HAVE_AVX2_PATH
  if (simd_level() >= 2 && skin.fits16 && w <= 30000)
    return skin_row16_avx512(p, w, skin, bgr ? 2 : 0, bgr ? 0 : 2, m, cnt, sx);
  if (cpu_has_avx2() && skin.fits16 && w <= 30000)
    return skin_row16_avx2(p, w, skin, bgr ? 2 : 0, bgr ? 0 : 2, m, cnt, sx);
  if (cpu_has_avx2())
    return bgr ? skin_row_bgr_avx2(p, w, skin, m, cnt, sx)
               : skin_row_rgb_avx2(p, w, skin, m, cnt, sx);
#endif
  return bgr ? skin_row_bgr(p, w, skin, m, cnt, sx) : skin_row_rgb(p, w, skin, m, cnt, sx);
}
}  // namespace

int limit_simd(int level) noexcept {
#if MEALASSIST_HAVE_AVX2_PATH
  g_simd_limit.store(std::clamp(level, 0, 2), std::memory_order_relaxed);
  return simd_level();
#else
  (void)level;
  return 0;
#endif
}

Blob skin_pass(const RgbView& img, const CompiledSkin& skin, RectI rect,
               std::span<std::uint8_t> mask) noexcept {
  Blob b;
  b.x0 = rect.x + rect.width;
  b.y0 = rect.y + rect.height;
  for (int y = 0; y < rect.height; ++y) {
    std::uint8_t* m = mask.data() + static_cast<std::size_t>(y) * rect.width;
    int cnt = 0;
    long sx = 0;
    skin_row_any(img, rect.x, rect.y + y, rect.width, skin, m, cnt, sx);
    if (cnt) {
      b.area += cnt;
      b.sum_x += static_cast<double>(sx) + static_cast<double>(cnt) * rect.x;
      b.sum_y += static_cast<double>(cnt) * (rect.y + y);
      b.y0 = std::min(b.y0, rect.y + y);
      b.y1 = std::max(b.y1, rect.y + y);
    }
  }
  return b;
}

int skin_median_r(const RgbView& img, RectI rect, std::span<const std::uint8_t> mask,
                  int step) noexcept {
  int hist[256] = {};
  int n = 0;
  const int ri = channels_of(img.order).r;
  for (int y = 0; y < rect.height; y += step) {
    const std::uint8_t* m = mask.data() + static_cast<std::size_t>(y) * rect.width;
    const std::uint8_t* p = px(img, rect.x, rect.y + y);
    for (int x = 0; x < rect.width; x += step)
      if (m[x]) {
        ++hist[p[3 * x + ri]];
        ++n;
      }
  }
  if (n == 0) return 0;
  int acc = 0;
  for (int v = 0; v < 256; ++v) {
    acc += hist[v];
    if (2 * acc >= n) return v;
  }
  return 255;
}

void row_profile(const RgbView& img, const CompiledSkin& skin, RectI face, RectI mask_rect,
                 std::span<const std::uint8_t> mask, int n, std::span<float> raw,
                 std::span<float> out) noexcept {
  if (face.empty()) return;
  const Channels c = channels_of(img.order);
  auto test_px = [&](int x, int y) {
    const std::uint8_t* p = px(img, x, y);
    return skin.test(p[c.r], p[c.g], p[c.b]);
  };
  const float inv_w = 1.0f / static_cast<float>(face.width);
  for (int yy = 0; yy < face.height; ++yy) {
    const int y = face.y + yy;
    int cnt = 0;
    const bool row_in = y >= mask_rect.y && y < mask_rect.y + mask_rect.height;
    const int in0 = row_in ? std::max(face.x, mask_rect.x) : face.x + face.width;
    const int in1 = row_in ? std::min(face.x + face.width, mask_rect.x + mask_rect.width) : in0;
    for (int x = face.x; x < std::min(in0, face.x + face.width); ++x) cnt += test_px(x, y);
    if (in1 > in0) {
      const std::uint8_t* m =
          mask.data() + static_cast<std::size_t>(y - mask_rect.y) * mask_rect.width;
      for (int x = in0; x < in1; ++x) cnt += m[x - mask_rect.x];
    }
    for (int x = std::max(in1, face.x); x < face.x + face.width; ++x) cnt += test_px(x, y);
    raw[static_cast<std::size_t>(yy)] = static_cast<float>(cnt) * inv_w;
  }
  // Running mean over y-n .. y+n (rows that exist).
  double acc = 0.0;
  const int h = face.height;
  for (int yy = 0; yy < std::min(n, h); ++yy) acc += raw[static_cast<std::size_t>(yy)];
  for (int yy = 0; yy < h; ++yy) {
    if (yy + n < h) acc += raw[static_cast<std::size_t>(yy + n)];
    if (yy - n - 1 >= 0) acc -= raw[static_cast<std::size_t>(yy - n - 1)];
    const int lo = std::max(0, yy - n), hi = std::min(h - 1, yy + n);
    out[static_cast<std::size_t>(yy)] = static_cast<float>(acc / (hi - lo + 1));
  }
}

void dark_mask(const RgbView& img, RectI rect, int t, std::span<std::uint8_t> mask) noexcept {
  const int ri = channels_of(img.order).r;
#if MEALASSIST_HAVE_AVX2_PATH
  const bool avx2 = cpu_has_avx2();
#endif
  for (int y = 0; y < rect.height; ++y) {
    const std::uint8_t* p = px(img, rect.x, rect.y + y) + ri;
    std::uint8_t* m = mask.data() + static_cast<std::size_t>(y) * rect.width;
#if MEALASSIST_HAVE_AVX2_PATH
    if (avx2) {
      dark_row_avx2(p, rect.width, t, m);
      continue;
    }
#endif
    dark_row(p, rect.width, t, m);
  }
}

void local_dark_mask(const RgbView& img, RectI rect, int radius, double ratio,
                     std::span<std::uint32_t> integral, std::span<std::uint8_t> mask) noexcept {
  const int w = rect.width, h = rect.height, ri = channels_of(img.order).r;
  const std::size_t W = static_cast<std::size_t>(w) + 1;
  for (std::size_t x = 0; x < W; ++x) integral[x] = 0;
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* p = px(img, rect.x, rect.y + y) + ri;
    std::uint32_t row = 0;
    std::uint32_t* cur = integral.data() + (static_cast<std::size_t>(y) + 1) * W;
    const std::uint32_t* up = cur - W;
    cur[0] = 0;
    for (int x = 0; x < w; ++x) {
      row += p[3 * x];
      cur[x + 1] = up[x + 1] + row;
    }
  }
  // R < ratio * sum / n  <=>  R * n * 256 < k * sum, k = round(ratio * 256).
  const long k = std::lround(ratio * 256.0);
  std::uint32_t* cs = integral.data() + (static_cast<std::size_t>(h) + 1) * W;  // spare row
  const int side = 2 * radius + 1;
  for (int y = 0; y < h; ++y) {
    const int y0 = std::max(0, y - radius), y1 = std::min(h, y + radius + 1);
    const std::uint32_t* top = integral.data() + static_cast<std::size_t>(y0) * W;
    const std::uint32_t* bot = integral.data() + static_cast<std::size_t>(y1) * W;
    const std::uint8_t* p = px(img, rect.x, rect.y + y) + ri;
    std::uint8_t* m = mask.data() + static_cast<std::size_t>(y) * w;
    auto general = [&](int x) {
      const int x0 = std::max(0, x - radius), x1 = std::min(w, x + radius + 1);
      const long sum = static_cast<long>(bot[x1]) - bot[x0] - top[x1] + top[x0];
      const long n = static_cast<long>(x1 - x0) * (y1 - y0);
      m[x] = static_cast<long>(p[3 * x]) * n * 256 < k * sum ? 1 : 0;
    };
    const long n_in = static_cast<long>(side) * (y1 - y0);
    if (w <= 2 * radius || n_in > 32768) {
      for (int x = 0; x < w; ++x) general(x);
      continue;
    }
    // Interior columns: the whole square is inside; 32-bit arithmetic (n <= 32768 keeps every
    // product below 2^31), a loop the compiler vectorises.
    for (std::size_t x = 0; x < W; ++x) cs[x] = bot[x] - top[x];
    for (int x = 0; x < radius; ++x) general(x);
    const std::int32_t n256 = static_cast<std::int32_t>(n_in * 256);
    const std::int32_t k32 = static_cast<std::int32_t>(k);
    for (int x = radius; x < w - radius; ++x) {
      const std::int32_t sum = static_cast<std::int32_t>(cs[x + radius + 1] - cs[x - radius]);
      m[x] = static_cast<std::int32_t>(p[3 * x]) * n256 < k32 * sum ? 1 : 0;
    }
    for (int x = std::max(radius, w - radius); x < w; ++x) general(x);
  }
}

void RunLabeler::reserve(int w, int h) {
  const std::size_t runs = static_cast<std::size_t>((w + 1) / 2) * static_cast<std::size_t>(h) + 1;
  if (runs_.capacity() < runs) runs_.reserve(runs);
  if (root_to_blob_.capacity() < runs) root_to_blob_.reserve(runs);
  if (blobs_.capacity() < runs) blobs_.reserve(runs);
}

int RunLabeler::find(int i) noexcept {
  while (runs_[static_cast<std::size_t>(i)].parent != i) {
    auto& r = runs_[static_cast<std::size_t>(i)];
    r.parent = runs_[static_cast<std::size_t>(r.parent)].parent;  // path halving
    i = r.parent;
  }
  return i;
}

void RunLabeler::label(std::span<const std::uint8_t> mask, int w, int h) {
  reserve(w, h);
  runs_.clear();
  int prev_begin = 0, prev_end = 0;  // runs of the previous row: [prev_begin, prev_end)
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* m = mask.data() + static_cast<std::size_t>(y) * w;
    const int row_begin = static_cast<int>(runs_.size());
    int x = 0;
    int p = prev_begin;
    while (x < w) {
      // Skip background 8 bytes at a time (dark pixels are sparse).
      while (x + 8 <= w) {
        std::uint64_t word;
        std::memcpy(&word, m + x, 8);
        if (word) break;
        x += 8;
      }
      while (x < w && !m[x]) ++x;
      if (x >= w) break;
      const int x0 = x;
      while (x < w && m[x]) ++x;
      const int x1 = x - 1;
      const int id = static_cast<int>(runs_.size());
      runs_.push_back({y, x0, x1, id});
      // 8-connected: previous-row runs overlapping [x0 - 1, x1 + 1].
      while (p < prev_end && runs_[static_cast<std::size_t>(p)].x1 < x0 - 1) ++p;
      for (int q = p; q < prev_end && runs_[static_cast<std::size_t>(q)].x0 <= x1 + 1; ++q) {
        const int a = find(id), b = find(q);
        if (a != b) runs_[static_cast<std::size_t>(std::max(a, b))].parent = std::min(a, b);
      }
    }
    prev_begin = row_begin;
    prev_end = static_cast<int>(runs_.size());
  }
  const std::size_t nr = runs_.size();
  root_to_blob_.resize(nr);
  blob_count_ = 0;
  blobs_.resize(std::max(blobs_.size(), nr));
  for (std::size_t i = 0; i < nr; ++i) {
    const int root = find(static_cast<int>(i));
    const Run& r = runs_[i];
    int bi;
    if (static_cast<std::size_t>(root) == i) {
      bi = static_cast<int>(blob_count_++);
      root_to_blob_[i] = bi;
      Blob& nb = blobs_[static_cast<std::size_t>(bi)];
      nb = Blob{};
      nb.x0 = r.x0;
      nb.y0 = r.y;
      nb.x1 = r.x1;
      nb.y1 = r.y;
    } else {
      bi = root_to_blob_[static_cast<std::size_t>(root)];  // root < i: already assigned
    }
    Blob& b = blobs_[static_cast<std::size_t>(bi)];
    const int len = r.x1 - r.x0 + 1;
    b.area += len;
    b.sum_x += 0.5 * len * (r.x0 + r.x1);
    b.sum_y += static_cast<double>(len) * r.y;
    b.x0 = std::min(b.x0, r.x0);
    b.x1 = std::max(b.x1, r.x1);
    b.y0 = std::min(b.y0, r.y);
    b.y1 = std::max(b.y1, r.y);
    if (r.x0 == 0 || r.x1 == w - 1 || r.y == 0 || r.y == h - 1) b.touches_border = true;
  }
}

int filter_nostril_candidates(std::span<const Blob> blobs, RectI rect, bool drop_border,
                              int area_min, int area_max, double ar_min, double ar_max,
                              std::span<NostrilCandidate> out, int* dropped) noexcept {
  int n = 0;
  int over = 0;
  for (const Blob& b : blobs) {
    if (drop_border && b.touches_border) continue;
    if (b.area < area_min || b.area > area_max) continue;
    const double ar = static_cast<double>(b.x1 - b.x0 + 1) / static_cast<double>(b.y1 - b.y0 + 1);
    if (!(ar > ar_min && ar < ar_max)) continue;
    if (n >= static_cast<int>(out.size())) {
      ++over;
      continue;
    }
    NostrilCandidate& c = out[static_cast<std::size_t>(n++)];
    c.area_px = b.area;
    c.aspect = ar;
    c.centroid = {rect.x + b.sum_x / b.area, rect.y + b.sum_y / b.area};
    c.box = {rect.x + b.x0, rect.y + b.y0, b.x1 - b.x0 + 1, b.y1 - b.y0 + 1};
  }
  if (dropped) *dropped = over;
  return n;
}

bool choose_nostril_pair(std::span<const NostrilCandidate> cands, std::span<const float> profile,
                         RectI face, const PairRules& rules, PairChoice& out) noexcept {
  auto w_at = [&](double y) -> double {
    if (profile.empty()) return 0.0;
    const long row = std::lround(y) - face.y;
    const long i = std::clamp(row, 0L, static_cast<long>(profile.size()) - 1);
    return profile[static_cast<std::size_t>(i)];
  };
  bool found = false;
  const int n = static_cast<int>(cands.size());
  for (int m = 0; m < n; ++m)
    for (int k = m + 1; k < n; ++k) {
      const NostrilCandidate& a = cands[static_cast<std::size_t>(m)];
      const NostrilCandidate& b = cands[static_cast<std::size_t>(k)];
      const double ratio = static_cast<double>(a.area_px) / b.area_px;
      if (!(ratio > rules.area_ratio_min && ratio < rules.area_ratio_max)) continue;
      const double dx = b.centroid.x - a.centroid.x, dy = b.centroid.y - a.centroid.y;
      if (dx == 0.0) continue;  // vertical pair: slope infinite
      const double slope = dy / dx;
      if (!(std::abs(slope) < rules.slope_max)) continue;
      const double d = std::hypot(dx, dy);
      if (!(d < rules.distance_max)) continue;
      double e = (rules.slope_weight * std::abs(slope) + d) * (1.0 - w_at(a.centroid.y)) *
                 (1.0 - w_at(b.centroid.y));
      if (rules.position_weight > 0.0) {
        const double mx = (a.centroid.x + b.centroid.x) / 2.0 - rules.expected.x;
        const double my = (a.centroid.y + b.centroid.y) / 2.0 - rules.expected.y;
        e *= 1.0 + rules.position_weight * (mx * mx + my * my) /
                       (static_cast<double>(face.width) * face.width);
      }
      if (!found || e < out.score) {
        found = true;
        const bool a_left = a.centroid.x < b.centroid.x;
        out.first = a_left ? m : k;
        out.second = a_left ? k : m;
        out.score = e;
        out.slope = slope;
        out.distance = d;
      }
    }
  return found;
}

RotatedRectF mouth_search_rect(PointF left, PointF right, double h_nose, double w_ratio,
                               double h_under_ratio, double alpha, double beta) noexcept {
  const PointF c{(left.x + right.x) / 2.0, (left.y + right.y) / 2.0};
  const double ang = std::atan2(right.y - left.y, right.x - left.x);
  const double W = w_ratio * h_nose, h_under = h_under_ratio * h_nose;
  const double width = std::max(0.0, W - 2.0 * beta);
  const double height = std::max(0.0, h_under - alpha);
  const double mid_v = (alpha + h_under) / 2.0;
  // Downward perpendicular of the axis (cos, sin) is (-sin, cos).
  const double nx = -std::sin(ang), ny = std::cos(ang);
  return RotatedRectF{{c.x + nx * mid_v, c.y + ny * mid_v}, width, height, ang};
}

PointF rotated_to_image(const RotatedRectF& r, int cols, int rows, double u, double v) noexcept {
  const double ca = std::cos(r.angle_rad), sa = std::sin(r.angle_rad);
  const double lu = u - cols / 2.0, lv = v - rows / 2.0;
  return {r.centre.x + lu * ca - lv * sa, r.centre.y + lu * sa + lv * ca};
}

void sample_dark_rotated(const RgbView& img, const RotatedRectF& r, int t, int cols, int rows,
                         std::span<std::uint8_t> mask) noexcept {
  const double ca = std::cos(r.angle_rad), sa = std::sin(r.angle_rad);
  const int ri = channels_of(img.order).r;
  // Sample (u, v) sits at centre + (u + .5 - cols/2) * (ca, sa) + (v + .5 - rows/2) * (-sa, ca);
  // walk each row in 16.16 fixed point and take the nearest pixel.
  constexpr double kOne = 65536.0;
  const long du = std::lround(ca * kOne), dv = std::lround(sa * kOne);
  for (int v = 0; v < rows; ++v) {
    const double lv = v + 0.5 - rows / 2.0, lu0 = 0.5 - cols / 2.0;
    const double x0 = r.centre.x - lv * sa + lu0 * ca, y0 = r.centre.y + lv * ca + lu0 * sa;
    long fx = std::lround((x0 + 0.5) * kOne), fy = std::lround((y0 + 0.5) * kOne);
    std::uint8_t* m = mask.data() + static_cast<std::size_t>(v) * cols;
    for (int u = 0; u < cols; ++u, fx += du, fy += dv) {
      const long x = fx >> 16, y = fy >> 16;  // floor(pos + 0.5): nearest pixel
      std::uint8_t d = 0;
      if (fx >= 0 && fy >= 0 && x < img.width && y < img.height) {
        const int val = px(img, static_cast<int>(x), static_cast<int>(y))[ri];
        d = val < t ? 1 : 0;
      }
      m[u] = d;
    }
  }
}

}  // namespace mealassist::vision::detail
