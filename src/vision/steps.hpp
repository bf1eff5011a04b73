// The detector's building blocks, one function per step of SPEC section 4. Private to the
// vision module (the Detector strings them together); tests and the benchmark use them
// directly. Every function works on caller-owned buffers and allocates nothing.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "mealassist/vision/detector.hpp"

namespace mealassist::vision::detail {

/// The skin rule (3.8) compiled to integer arithmetic. test(R, G, B) on one pixel; test_sum
/// on channel sums of n pixels, equivalent to the rule on their mean (R/n, G/n, B/n).
struct CompiledSkin {
  int r_max = 0, g_max = 0, b_max = 0, rg_min = 0, gb_min = 0;
  int sum_min = 0;  // R + G + B >= sum_min (0: always)
  int rb_1e4 = 0;   // rb_factor * 10000
  int r_lo = 0, r_hi = 0, g_lo = 0, g_hi = 0, b_lo = 0, b_hi = 0;  // fractions * 10000

  /// The same rule as reduced fractions for a 16-bit SIMD kernel: every product stays below
  /// 65536 (fits16 false when a threshold's fraction is too fine; the 32-bit path is used).
  struct Frac {
    int num = 0, den = 1;
  };
  bool fits16 = false;
  Frac rb, rlo, rhi, glo, ghi, blo, bhi;

  explicit CompiledSkin(const SkinRule& rule);
  CompiledSkin() = default;

  /// Rule on channel sums over n pixels (n = 1: a single pixel).
  bool test_sum(int r, int g, int b, int n) const noexcept {
    const int s = r + g + b;
    const int r4 = r * 10000, g4 = g * 10000, b4 = b * 10000;
    return (s >= sum_min * n) & (r < r_max * n) & (g < g_max * n) & (b < b_max * n) &
           (r - g > rg_min * n) & (r4 > rb_1e4 * b) & (g - b > gb_min * n) & (r4 > r_lo * s) &
           (r4 < r_hi * s) & (g4 > g_lo * s) & (g4 < g_hi * s) & (b4 > b_lo * s) & (b4 < b_hi * s);
  }
  bool test(int r, int g, int b) const noexcept { return test_sum(r, g, b, 1); }

  /// The rule applied to the image darkened by gain (0 < gain <= 1), without touching a
  /// pixel: the ratios and R/G/B orderings do not change with a uniform gain, the upper limits
  /// become ceil(limit / gain) (capped at 256) and the difference margins floor(margin / gain).
  CompiledSkin scaled_for_gain(double gain) const noexcept;
};

/// Channel byte offsets of a view's pixel order.
struct Channels {
  int r, g, b;
};
inline Channels channels_of(ChannelOrder o) noexcept {
  return o == ChannelOrder::bgr ? Channels{2, 1, 0} : Channels{0, 1, 2};
}

/// Block side for an image `width` pixels wide: round(block_px_at_640 * width / 640), >= 4.
int block_size_for(int width, int block_px_at_640) noexcept;

/// Exposure normalisation: the gain <= 1 that brings the 95th percentile of R over the mosaic
/// sample points down to target (1 when it is already there).
double exposure_gain(const RgbView& img, int block_px, double target) noexcept;

/// The q-quantile of R + G + B over the mosaic's sample points (the points of step 2).
int mosaic_sum_quantile(const RgbView& img, int block_px, double q) noexcept;

/// Mean colour of a block's 16 representative points (3.9), as channel sums over 16 samples.
struct BlockSums {
  int r = 0, g = 0, b = 0;
};
BlockSums block_sums(const RgbView& img, int bx, int by, int block_px) noexcept;

/// Step 2-3a: mosaic + skin rule: out[by * cols + bx] = 1 when the block mean is skin.
/// Returns the number of skin blocks. out.size() >= cols * rows.
int mosaic_skin(const RgbView& img, const CompiledSkin& skin, int block_px, int cols, int rows,
                std::span<std::uint8_t> out) noexcept;

/// Step 3b (3.10): out = (3x3 sum of g) >= min_count (outside the grid counts as 0).
void smooth3x3(std::span<const std::uint8_t> g, int cols, int rows, int min_count,
               std::span<std::uint8_t> out) noexcept;

/// Area and first moments of one component, in its grid's units.
struct Blob {
  int area = 0;
  double sum_x = 0.0;  // sum of column indices
  double sum_y = 0.0;
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;  // inclusive bounding box
  bool touches_border = false;           // touches the first / last row or column
};

/// Step 3c: largest 8-connected component of a small binary grid (flood fill with an
/// explicit stack; stack.size() >= cols * rows, labels.size() >= cols * rows).
Blob largest_component(std::span<const std::uint8_t> mask, int cols, int rows,
                       std::span<std::int32_t> labels, std::span<std::int32_t> stack) noexcept;

/// The out.size() largest 8-connected components, largest first (equal areas: the one met
/// first in row-major order first). Returns how many were written. largest_component is
/// largest_components with one slot.
int largest_components(std::span<const std::uint8_t> mask, int cols, int rows,
                       std::span<std::int32_t> labels, std::span<std::int32_t> stack,
                       std::span<Blob> out) noexcept;

/// The q-quantile (0..1) of R over rect, sampled every `step` pixels in x and y: the smallest
/// value v with at least q of the samples <= v (0 for an empty rect).
int quantile_r(const RgbView& img, RectI rect, double q, int step) noexcept;

/// The same over the samples of a rotated rectangle's unit grid (as sample_dark_rotated reads
/// them; samples outside the image are skipped).
int quantile_r_rotated(const RgbView& img, const RotatedRectF& r, int cols, int rows,
                       double q) noexcept;

/// Step 4a: the 3k x 4k face rectangle (aspect w:h) centred on (cx, cy) for area S (px),
/// k = sqrt(S / (aw * ah)), clipped to the image.
RectI face_rectangle(double cx, double cy, double area_px, double aw, double ah, int img_w,
                     int img_h) noexcept;

/// Caps the SIMD kernels used (0 = portable C++, 1 = AVX2, 2 = AVX-512BW; the CPU's own
/// limit still applies); returns the level now in use. For tests and benchmarks only: not
/// thread-safe. Every level gives bit-identical results.
int limit_simd(int level) noexcept;

/// Step 4b: second pass: skin rule on every pixel of rect; writes mask (rect.width per row,
/// row-major, 1 = skin) and returns count and moments (image pixel indices).
Blob skin_pass(const RgbView& img, const CompiledSkin& skin, RectI rect,
               std::span<std::uint8_t> mask) noexcept;

/// Median R of the skin pixels of the mask, sampled every `step` pixels in x and y.
int skin_median_r(const RgbView& img, RectI rect, std::span<const std::uint8_t> mask,
                  int step) noexcept;

/// Step 5 (3.11, 3.12): w[y] = skin pixels of row y of `face` / face.width, then
/// w'[y] = mean of w over rows y-n .. y+n that exist. Pixels inside `mask_rect` are read from
/// its mask, others are tested. raw.size(), out.size() >= face.height.
void row_profile(const RgbView& img, const CompiledSkin& skin, RectI face, RectI mask_rect,
                 std::span<const std::uint8_t> mask, int n, std::span<float> raw,
                 std::span<float> out) noexcept;

/// Step 6a (3.1): mask = R < t over rect (rect.width per row).
void dark_mask(const RgbView& img, RectI rect, int t, std::span<std::uint8_t> mask) noexcept;

/// Step 6a, relative variant: mask = R < ratio x (mean R over the (2 radius + 1)^2 square
/// around the pixel, clipped to rect), over rect; ratio applied at 1/256 resolution.
/// integral.size() >= (w + 1) * (h + 2) (an integral image and one spare row).
void local_dark_mask(const RgbView& img, RectI rect, int radius, double ratio,
                     std::span<std::uint32_t> integral, std::span<std::uint8_t> mask) noexcept;

/// Run-based 8-connected labelling of a binary mask (hand-written: only small regions are
/// labelled). Scratch grows on first use only; label() allocates nothing once warm.
class RunLabeler {
 public:
  /// Labels mask (w x h, row-major). Components in blobs(); coordinates in mask pixels.
  void label(std::span<const std::uint8_t> mask, int w, int h);
  std::span<const Blob> blobs() const noexcept { return {blobs_.data(), blob_count_}; }
  /// Sizes the scratch for masks up to w x h (label() does it too).
  void reserve(int w, int h);

 private:
  struct Run {
    int y, x0, x1;  // inclusive
    int parent;
  };
  int find(int i) noexcept;
  std::vector<Run> runs_;
  std::vector<int> root_to_blob_;
  std::vector<Blob> blobs_;
  std::size_t blob_count_ = 0;
};

/// Step 6b: border / area / aspect filters (3.6.1) on blobs of a mask covering `rect`,
/// candidates in image pixels. Returns the number kept; *dropped counts overflow.
int filter_nostril_candidates(std::span<const Blob> blobs, RectI rect, bool drop_border,
                              int area_min, int area_max, double ar_min, double ar_max,
                              std::span<NostrilCandidate> out, int* dropped) noexcept;

/// Step 6c's rules for a pair of nostril candidates m, n (3.13 - 3.15); the defaults are the
/// thesis's numbers (its distance_max, 50 px, is for a 640 x 480 frame).
struct PairRules {
  double area_ratio_min = 1.0 / 3.0;  ///< S_m / S_n must be in (min, max), exclusive
  double area_ratio_max = 3.0;
  double slope_max = 0.5;      ///< |dy / dx| < this (3.13)
  double distance_max = 50.0;  ///< centroid distance d < this, px (3.14)
  double slope_weight = 10.0;  ///< e = (weight * |slope| + d) (1 - w'[ym]) (1 - w'[yn]) (3.15)
  /// > 0 (not in the thesis): e is multiplied by 1 + weight * (distance of the pair's
  /// midpoint from `expected` / face width)^2.
  double position_weight = 0.0;
  PointF expected{};  ///< image pixels
};

/// Step 6c: pair filters and score (PairRules) over all pairs; profile is w' over the rows
/// of `face`. Returns false when no pair passes. first is the image-left one.
struct PairChoice {
  int first = -1, second = -1;
  double score = 0.0, slope = 0.0, distance = 0.0;
};
bool choose_nostril_pair(std::span<const NostrilCandidate> cands, std::span<const float> profile,
                         RectI face, const PairRules& rules, PairChoice& out) noexcept;

/// Step 7a (3.16 - 3.22): the mouth search rectangle below the nostril centre, turned with
/// the nostril axis: along the axis from -(W/2 - beta) to +(W/2 - beta), along the downward
/// perpendicular from alpha to h_under.
RotatedRectF mouth_search_rect(PointF left, PointF right, double h_nose, double w_ratio,
                               double h_under_ratio, double alpha, double beta) noexcept;

/// Step 7b: samples the rotated rectangle on a unit grid (nearest pixel) into mask
/// (cols x rows, 1 = R < t; outside the image = 0). cols/rows = rounded side lengths.
void sample_dark_rotated(const RgbView& img, const RotatedRectF& r, int t, int cols, int rows,
                         std::span<std::uint8_t> mask) noexcept;

/// Maps a point of the rotated rectangle's sample grid to image pixels: the sample of column
/// u, row v has its centre at (u + 0.5, v + 0.5) in grid units.
PointF rotated_to_image(const RotatedRectF& r, int cols, int rows, double u, double v) noexcept;

}  // namespace mealassist::vision::detail
