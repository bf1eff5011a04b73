// The detection pipeline of SPEC section 4 (thesis chapter 3), step by step.
#include "mealassist/vision/detector.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "mealassist/vision/align.hpp"
#include "mealassist/vision/landmarks68.hpp"
#include "vision/steps.hpp"

namespace mealassist::vision {

using namespace detail;

namespace {
template <typename T>
void grow(std::vector<T>& v, std::size_t n) {
  if (v.size() < n) v.resize(n);
}

// The sample grid of a rotated rectangle: one sample per pixel of its sides, at most the
// image's larger side each way.
struct Grid {
  int cols = 0, rows = 0;
};
Grid grid_of(const RotatedRectF& r, const RgbView& img) {
  const int cap = std::max(img.width, img.height);
  return {std::clamp(static_cast<int>(std::lround(r.width_px)), 0, cap),
          std::clamp(static_cast<int>(std::lround(r.height_px)), 0, cap)};
}

// The axis-aligned extent of some points.
struct Bounds {
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  void add(const PointF& p) {
    x0 = std::min(x0, p.x);
    y0 = std::min(y0, p.y);
    x1 = std::max(x1, p.x);
    y1 = std::max(y1, p.y);
  }
  /// The whole pixels it touches (floor / ceil), unclamped, of points in a frame where pixel k
  /// spans k .. k + 1 (the alignment's frame, or pixel edges).
  RectI pixels() const {
    const int a = static_cast<int>(std::floor(x0)), b = static_cast<int>(std::floor(y0));
    return {a, b, static_cast<int>(std::ceil(x1)) - a, static_cast<int>(std::ceil(y1)) - b};
  }
};
// The pixels x0..x1 x y0..y1 (end exclusive) moved inside a w x h image, at least one pixel.
RectI inside_image(int x0, int y0, int x1, int y1, int w, int h) {
  const int ax = std::clamp(x0, 0, w - 1), ay = std::clamp(y0, 0, h - 1);
  const int bx = std::clamp(x1, ax + 1, w), by = std::clamp(y1, ay + 1, h);
  return {ax, ay, bx - ax, by - ay};
}
// A square window's pixels inside a w x h image (the coarse rectangle of a scan or track; the
// window in the alignment's frame, where pixel k spans k .. k + 1).
RectI window_pixels(const Window& win, int w, int h) {
  auto px = [](double v) { return static_cast<int>(std::lround(v)); };
  return inside_image(px(win.cx - win.side / 2), px(win.cy - win.side / 2),
                      px(win.cx + win.side / 2), px(win.cy + win.side / 2), w, h);
}
// The centre of a window of the alignment's frame in the image frame.
PointF centre_in_image(const Window& w) noexcept { return to_image_frame(PointF{w.cx, w.cy}); }
// A frame's empty result with only its mosaic grid (blocks of b px) filled in.
DetectionResult grid_result(const RgbView& img, int b) noexcept {
  DetectionResult r;
  r.block_px = b;
  r.grid_cols = img.width / b;
  r.grid_rows = img.height / b;
  return r;
}
}  // namespace

struct Detector::Impl {
  DetectorConfig cfg;
  CompiledSkin skin;
  DetectionResult result;
  CompiledSkin frame_skin;  // the rule for this frame (scaled by the exposure gain)
  // scratch (grows only)
  std::vector<std::uint8_t> grid_skin, grid_smooth;
  std::array<Window, kMaxSearchWindows> search_windows{};  // the scan (align_search_*)
  struct SearchPick {
    double score;  // face score after the linear stages
    Shape68 shape;
    RectI coarse;     // the start's rectangle inside the image (r.coarse_face when it wins)
    PointF centroid;  // its centre (r.coarse_centroid)
    int blocks = -1;  // a skin candidate's blocks (r.face_blocks), -1 for other starts
  };
  std::array<SearchPick, kMaxSearchKeep> search_picks{};
  std::vector<std::int32_t> grid_labels, grid_stack;
  std::vector<std::uint8_t> skin_mask, dark, mouth_mask;
  std::vector<float> profile_raw, profile;
  std::vector<std::uint32_t> integral;
  std::size_t profile_len = 0;
  RunLabeler nostril_labeler, mouth_labeler;
  const AlignModel* model = nullptr;  // learned alignment (the built-in model)
  AlignScratch align_scratch;
  // A tracked frame's points under the find bar (run_tracked; have_weak), then the better of
  // them and the search's best where the tracked face was (run): kept when they pass the
  // looser tracking bar (track_keep_margin) and the fresh search finds no face.
  bool have_weak = false;
  Shape68 weak_shape{};
  double weak_score = 0.0;
  // The search's best candidate under the find bar (run_aligned; NaN score: none).
  Shape68 search_best_shape{};
  double search_best_score = 0.0;

  explicit Impl(const DetectorConfig& c) : cfg(c), skin(c.skin) {
    if (c.learned_alignment) {
      model = c.align_model ? c.align_model.get() : &AlignModel::builtin();
      model->check();  // a hand-built or edited model must fit its descriptors
      align_scratch.reserve(*model);
    }
  }

  void reserve(int w, int h) {
    const int b = block_size_for(w, cfg.block_px_at_640);
    const std::size_t cells = static_cast<std::size_t>(w / b + 1) * (h / b + 1);
    grow(grid_skin, cells);
    grow(grid_smooth, cells);
    grow(grid_labels, cells);
    grow(grid_stack, cells);
    const std::size_t pixels = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    grow(skin_mask, pixels);
    grow(dark, pixels);
    grow(integral, static_cast<std::size_t>(w + 1) * static_cast<std::size_t>(h + 2));
    const int m = std::max(w, h);
    grow(mouth_mask, static_cast<std::size_t>(m) * m);
    grow(profile_raw, static_cast<std::size_t>(h));
    grow(profile, static_cast<std::size_t>(h));
    nostril_labeler.reserve(w, h);
    mouth_labeler.reserve(m, m);
  }

  // The tracked frame first (with a FaceTrack), else (or when it fails) the search; a face the
  // search does not find is then kept on the tracking bar when it passed that.
  void run(const RgbView& img, DetectionResult& r, const FaceTrack* track = nullptr);
  void search(const RgbView& img, DetectionResult& r, const FaceTrack* track);
  // Steps 4 - 9 on one mosaic component (r holds the mosaic results).
  void from_component(const RgbView& img, const Blob& comp, DetectionResult& r);
  // Its steps: the face (false: none), the nostrils' dark mask (returns where it was
  // searched), the nostril pair (false: none), the mouth.
  bool face_from_component(const RgbView& img, const Blob& comp, DetectionResult& r);
  RectI nostril_dark_mask(const RgbView& img, DetectionResult& r);
  bool choose_nostrils(const RgbView& img, const RectI& nrect, DetectionResult& r);
  void find_mouth(const RgbView& img, DetectionResult& r);
  void search_eyes(const RgbView& img, DetectionResult& r);
  // Samples R < t over the rectangle's grid (mouth_mask), labels it (mouth_labeler) and
  // returns the largest component, or null when there is none.
  const Blob* largest_dark(const RgbView& img, const RotatedRectF& rect, int t, Grid g) {
    sample_dark_rotated(img, rect, t, g.cols, g.rows, mouth_mask);
    mouth_labeler.label(mouth_mask, g.cols, g.rows);
    const Blob* best = nullptr;
    for (const Blob& b : mouth_labeler.blobs())
      if (!best || b.area > best->area) best = &b;
    return best;
  }
  // Steps 4-9 with the learned alignment, over the mosaic candidates, the retry starts and
  // the scan.
  void run_aligned(const RgbView& img, std::span<const Blob> comps, DetectionResult& r);
  // The trees from the window of the previous frame's points (else the cascade once more from
  // that window); true (r filled as run_aligned fills it, r.tracked) when the face score passes.
  // Points under the find bar are left in weak_shape (have_weak).
  bool run_tracked(const RgbView& img, const FaceTrack& track, DetectionResult& r);
  // r as a tracked frame with these points (face score `score`) from the previous ones.
  bool take_tracked(const RgbView& img, const Shape68& previous, const Shape68& shape, double score,
                    DetectionResult& r);
  // Steps 5-9 on the chosen shape (face score `best`, above the threshold).
  void finish_aligned(const RgbView& img, Shape68 shape, DetectionResult& r);
  // The scan's windows (align_search_*) in search_windows, smallest size first, row by row;
  // returns how many.
  int search_grid(const RgbView& img);
  // The scan: its windows (slice `slice` of `slices`) through the linear stages and the face
  // score, offered to search_picks (r: the scan's window count and those the gates turned
  // away).
  void scan_picks(const RgbView& img, DetectionResult& r, int slice, int slices, int keep,
                  int& kept);
  // Keeps p among the `keep` best picks so far (search_picks[0 .. kept), best first; the
  // earlier one on a tie).
  void offer(const SearchPick& p, int keep, int& kept);
  // One start (window w; its rectangle, centre and skin blocks for r when it wins) through the
  // linear stages (with `gate`, the scan gates) and the face score, offered as a pick.
  // Returns align_scan's answer: 1 scored, 0 a gate turned it away, -1 a degenerate window.
  int offer_start(const RgbView& img, const Window& w, const RectI& coarse, const PointF& centroid,
                  int blocks, bool gate, int keep, int& kept);
  // Step 4's rectangle of a skin component (blocks of B px): its centroid (block centres) and
  // the face_aspect rectangle of its area around it, inside the image (empty: none).
  RectI component_rectangle(const RgbView& img, const Blob& comp, int B, PointF& centroid) const;
  // A frame of a stream with nobody in it for a while: every start of this frame (the skin
  // candidates, this slice's retry starts and scan windows) through the linear stages and
  // the face score, and only the best of them (the slice's share of align_search_keep, at
  // least one) on through the trees, best first, until one passes.
  void run_idle(const RgbView& img, std::span<const Blob> comps, DetectionResult& r, int slice,
                int slices);
};

namespace {
// The retry starts around a rectangle's window: x 0.75, x 1.33, higher, lower, left, right.
constexpr std::array<std::array<double, 3>, 6> kRetryStarts = {{{0.0, 0.0, 0.75},
                                                                {0.0, 0.0, 1.33},
                                                                {0.0, -0.15, 1.0},
                                                                {0.0, 0.15, 1.0},
                                                                {-0.15, 0.0, 1.0},
                                                                {0.15, 0.0, 1.0}}};
// Two windows of one face: centres within a quarter of the first's side, sides within 1.25 x.
bool same_place(const Window& a, const Window& b) {
  return std::hypot(a.cx - b.cx, a.cy - b.cy) < 0.25 * a.side && b.side < 1.25 * a.side &&
         a.side < 1.25 * b.side;
}
Window retry_window(const Window& w0, int k) {
  const auto& q = kRetryStarts[static_cast<std::size_t>(k)];
  return {w0.cx + q[0] * w0.side, w0.cy + q[1] * w0.side, w0.side * q[2]};
}
}  // namespace

void Detector::Impl::offer(const SearchPick& p, int keep, int& kept) {
  if (kept == keep && !(p.score > search_picks[static_cast<std::size_t>(kept - 1)].score)) {
    return;
  }
  // Insert in descending order (the last one drops out when all are kept).
  int at = std::min(kept, keep - 1);
  while (at > 0 && search_picks[static_cast<std::size_t>(at - 1)].score < p.score) {
    search_picks[static_cast<std::size_t>(at)] = search_picks[static_cast<std::size_t>(at - 1)];
    --at;
  }
  search_picks[static_cast<std::size_t>(at)] = p;
  kept = std::min(kept + 1, keep);
}

int Detector::Impl::offer_start(const RgbView& img, const Window& w, const RectI& coarse,
                                const PointF& centroid, int blocks, bool gate, int keep,
                                int& kept) {
  if (!std::isfinite(w.side) || w.side < 4.0) {
    return -1;
  }
  SearchPick p{0.0, place_mean_shape(*model, w), coarse, centroid, blocks};
  const int ran = align_scan(img, *model, align_scratch, p.shape, gate);
  if (ran != 1) {
    return ran;
  }
  p.score = face_score(img, *model, p.shape, align_scratch);
  if (std::isfinite(p.score)) {
    offer(p, keep, kept);
  }
  return 1;
}

RectI Detector::Impl::component_rectangle(const RgbView& img, const Blob& comp, int B,
                                          PointF& centroid) const {
  // Block (bx, by) covers pixels bx*B .. bx*B + B-1: its centre is bx*B + (B-1)/2.
  centroid = {comp.sum_x / comp.area * B + (B - 1) / 2.0,
              comp.sum_y / comp.area * B + (B - 1) / 2.0};
  return face_rectangle(centroid.x, centroid.y, static_cast<double>(comp.area) * B * B,
                        cfg.face_aspect_w, cfg.face_aspect_h, img.width, img.height);
}

int Detector::Impl::search_grid(const RgbView& img) {
  return scan_windows(img.width, img.height, cfg.align_search_scales, cfg.align_search_min_side,
                      cfg.align_search_step, search_windows);
}

void Detector::Impl::scan_picks(const RgbView& img, DetectionResult& r, int slice, int slices,
                                int keep, int& kept) {
  const AlignModel& m = *model;
  const int n = search_grid(img);
  r.scan_slice = slice;
  r.scan_slices = slices;
  const bool gate = cfg.align_search_gate && m.has_scan_gate();
  for (int k = slice; k < n; k += slices) {
    ++r.search_windows;
    const Window& w = search_windows[static_cast<std::size_t>(k)];
    if (offer_start(img, w, window_pixels(w, img.width, img.height), centre_in_image(w), -1, gate,
                    keep, kept) == 0) {
      ++r.search_gated;
    }
  }
}

void Detector::Impl::run_idle(const RgbView& img, std::span<const Blob> comps, DetectionResult& r,
                              int slice, int slices) {
  const DetectorConfig& c = cfg;
  const AlignModel& m = *model;
  const int B = r.block_px;
  const int keep = std::max(1, (c.align_search_keep + slices - 1) / slices);
  int kept = 0;
  RectI first{};  // the largest candidate's rectangle: the retry starts' centre
  for (const Blob& comp : comps) {
    if (comp.area < c.min_face_blocks) {
      continue;
    }
    PointF centroid;
    const RectI coarse = component_rectangle(img, comp, B, centroid);
    if (coarse.empty()) {
      continue;
    }
    if (first.empty()) {
      first = coarse;
    }
    offer_start(img, m.initial_window(coarse), coarse, centroid, comp.area, false, keep, kept);
  }
  if (!first.empty()) {
    const Window w0 = m.initial_window(first);
    const int n = std::min(c.align_retry_starts, static_cast<int>(kRetryStarts.size()));
    for (int k = slice % std::max(1, std::min(slices, n)); k < n; k += slices) {
      offer_start(img, retry_window(w0, k), first, centre_in_image(w0), -1, false, keep, kept);
    }
  }
  if (c.align_search_scales > 0) {
    scan_picks(img, r, slice, slices, keep, kept);
  }
  const double pass = m.face_threshold + c.align_face_margin;
  double best = -1e300;
  Shape68 shape{};
  for (int k = 0; k < kept && !(best > pass); ++k) {
    const SearchPick& p = search_picks[static_cast<std::size_t>(k)];
    Shape68 sh = p.shape;
    if (!ert_from_window(img, m, align_scratch, sh)) {
      continue;
    }
    const double score = face_score(img, m, sh, align_scratch);
    if (!std::isfinite(score) || !(score > best)) {
      continue;
    }
    best = score;
    shape = sh;
    r.coarse_face = p.coarse;
    r.coarse_centroid = p.centroid;
    if (p.blocks >= 0) {
      r.face_blocks = p.blocks;
    }
  }
  r.reason = comps.empty() && r.skin_blocks == 0 ? Reason::no_skin : Reason::no_face;
  r.face_score = best > -1e300 ? best : std::nan("");
  if (!(best > pass)) {
    return;
  }
  refine_alignment(img, m, c.align_refine_passes, align_scratch, shape, r.face_score);
  finish_aligned(img, shape, r);
}

bool Detector::Impl::run_tracked(const RgbView& img, const FaceTrack& track, DetectionResult& r) {
  const AlignModel& m = *model;
  const Shape68 previous = to_align_frame(track.shape);
  Shape68 shape = previous;
  const double pass = m.face_threshold + cfg.align_face_margin;
  // The last global stage and the trees from the previous points. Re-aligning a frame's points
  // from the last frame's does not settle on one shape: on a still face the points can circle
  // and now and then land where the face score fails; on a face an arm crosses, that global
  // stage can move the points off it. Then the trees alone from the previous points' window,
  // then the whole cascade from the mean shape in that window; the best of them is kept.
  double score = realign(img, m, align_scratch, shape);
  auto better = [&](bool ok, const Shape68& candidate) {
    const double v = ok ? face_score(img, m, candidate, align_scratch) : std::nan("");
    if (std::isfinite(v) && !(v <= score)) {
      score = v;
      shape = candidate;
    }
  };
  if (!(score > pass)) {
    Shape68 trees = previous;
    better(ert_from_window(img, m, align_scratch, trees), trees);
  }
  if (!(score > pass)) {
    Shape68 again;
    better(align(img, m, m.window_of(previous), align_scratch, again), again);
  }
  if (!std::isfinite(score)) return false;
  if (!(score > pass)) {
    // Under the find bar: perhaps kept on the looser one (run), if the search finds no face.
    have_weak = true;
    weak_shape = shape;
    weak_score = score;
    return false;
  }
  return take_tracked(img, previous, shape, score, r);
}

bool Detector::Impl::take_tracked(const RgbView& img, const Shape68& previous, const Shape68& shape,
                                  double score, DetectionResult& r) {
  const AlignModel& m = *model;
  r.tracked = true;
  r.face_score = score;
  // The previous points' window, inside the image, as the coarse rectangle.
  const Window w = m.window_of(previous);
  r.coarse_face = window_pixels(w, img.width, img.height);
  r.coarse_centroid = centre_in_image(w);
  r.reason = Reason::no_face;
  finish_aligned(img, shape, r);
  return r.shape_found;
}

void Detector::Impl::run_aligned(const RgbView& img, std::span<const Blob> comps,
                                 DetectionResult& r) {
  const DetectorConfig& c = cfg;
  const AlignModel& m = *model;
  const int B = r.block_px;
  double best = -1e300;
  Shape68 shape{};
  bool scored = false;
  // Scores an aligned shape; keeps it when it beats the best so far (true then).
  auto take = [&](const Shape68& sh) {
    const double score = face_score(img, m, sh, align_scratch);
    if (!std::isfinite(score) || (scored && !(score > best))) return false;
    scored = true;
    best = score;
    shape = sh;
    return true;
  };
  for (const Blob& comp : comps) {
    if (comp.area < c.min_face_blocks) continue;
    PointF centroid;
    const RectI coarse = component_rectangle(img, comp, B, centroid);
    if (coarse.empty()) continue;
    Shape68 sh;
    if (!align(img, m, m.initial_window(coarse), align_scratch, sh)) continue;
    if (take(sh)) {
      r.coarse_face = coarse;
      r.coarse_centroid = centroid;
      r.face_blocks = comp.area;
    }
  }
  // No candidate passed: more starts around the best one's rectangle (smaller / larger /
  // higher / lower), while any are left and none passes.
  const double pass = m.face_threshold + c.align_face_margin;
  if (scored && !(best > pass) && c.align_retry_starts > 0) {
    const Window w0 = m.initial_window(r.coarse_face);
    const int n = std::min(c.align_retry_starts, static_cast<int>(kRetryStarts.size()));
    for (int k = 0; k < n && !(best > pass); ++k) {
      Shape68 sh;
      if (align(img, m, retry_window(w0, k), align_scratch, sh)) take(sh);
    }
  }
  // Still none: the scan of the whole frame; the kept windows on through the trees.
  if (!(best > pass) && c.align_search_scales > 0) {
    int kept = 0;
    scan_picks(img, r, 0, 1, c.align_search_keep, kept);
    for (int k = 0; k < kept && !(best > pass); ++k) {
      const SearchPick& p = search_picks[static_cast<std::size_t>(k)];
      Shape68 sh = p.shape;
      if (!ert_from_window(img, m, align_scratch, sh) || !take(sh)) continue;
      // The window, inside the image, as the coarse rectangle (later steps read its pixels).
      r.coarse_face = p.coarse;
      r.coarse_centroid = p.centroid;
    }
  }
  // A frame without any skin that the scan did not save stays no_skin.
  r.reason = comps.empty() && r.skin_blocks == 0 ? Reason::no_skin : Reason::no_face;
  r.face_score = scored ? best : std::nan("");
  if (!scored || !(best > pass)) {
    search_best_shape = shape;
    search_best_score = r.face_score;
    return;
  }
  refine_alignment(img, *model, cfg.align_refine_passes, align_scratch, shape, r.face_score);
  finish_aligned(img, shape, r);
}

namespace {
// The face of the aligned points: their bounding box inside the image, and the points
// themselves (r.face, r.face_centroid, r.shape); false, r untouched, when a point is not
// finite or lies more than a frame outside the image (a model gone wrong: no face).
bool face_from_shape(const RgbView& img, const Shape68& shape, DetectionResult& r) {
  // Every point finite and within a frame of the image (else no face: a model gone wrong).
  const double lim = 2.0 * std::max(img.width, img.height);
  for (const PointF& p : shape)
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || std::abs(p.x) > lim || std::abs(p.y) > lim)
      return false;

  // `shape` and `d` are in the alignment's frame (pixel k spans k .. k + 1, so the image spans
  // 0 .. width); what goes into r is in the image frame (to_image_frame).
  // The face: the points' bounding box, inside the image.
  Bounds fb;
  for (const PointF& p : shape) fb.add(p);
  const RectI px = fb.pixels();
  r.face = inside_image(px.x, px.y, px.x + px.width, px.y + px.height, img.width, img.height);
  r.face_centroid = to_image_frame(PointF{(fb.x0 + fb.x1) / 2.0, (fb.y0 + fb.y1) / 2.0});
  r.face_found = true;
  r.shape_found = true;
  r.shape = to_image_frame(shape);
  return true;
}

// The nostrils and eyes of the aligned points (both inside the image), the pair's distance
// and slope, and h_nose from the eyes.
void nostrils_from_shape(const ShapePoints& d, DetectionResult& r) {
  r.nostrils_found = true;
  r.nostril_left = to_image_frame(d.nostril_left);
  r.nostril_right = to_image_frame(d.nostril_right);
  r.nostril_centre = to_image_frame(d.nostril_mid);
  r.pair_distance_px =
      std::hypot(d.nostril_right.x - d.nostril_left.x, d.nostril_right.y - d.nostril_left.y);
  r.pair_slope = d.nostril_right.x != d.nostril_left.x ? (d.nostril_right.y - d.nostril_left.y) /
                                                             (d.nostril_right.x - d.nostril_left.x)
                                                       : 0.0;
  r.eyes_found = true;
  r.eye_left = to_image_frame(d.eye_left);
  r.eye_right = to_image_frame(d.eye_right);
  // h_nose: eye midpoint to nostril midpoint, along the face's downward axis (perpendicular
  // to the eye line).
  const double ex = d.eye_right.x - d.eye_left.x, ey = d.eye_right.y - d.eye_left.y;
  const double el = std::max(1e-9, std::hypot(ex, ey));
  const double nx = -ey / el, ny = ex / el;  // image down for a level face
  r.h_nose_px = (d.nostril_mid.x - (d.eye_left.x + d.eye_right.x) / 2.0) * nx +
                (d.nostril_mid.y - (d.eye_left.y + d.eye_right.y) / 2.0) * ny;
  r.h_nose_from_eyes = true;
}

// The open / closed answer from the opening (align_open_gap > 0): the opening no more open
// than the 68-point trees' own lips (before the lip trees) say plus align_open_cap, over the
// cut.
bool open_by_opening(const DetectorConfig& c, const AlignModel& m, double opening,
                     const Shape68& before_lips) noexcept {
  double read = opening;
  if (m.has_lips() && c.align_open_cap < 1.0) {
    read = std::min(read, derive(before_lips).gap_ratio + c.align_open_cap);
  }
  return std::isfinite(read) && read > c.align_open_gap;
}
}  // namespace

void Detector::Impl::finish_aligned(const RgbView& img, Shape68 shape, DetectionResult& r) {
  const DetectorConfig& c = cfg;
  const AlignModel& m = *model;
  // The local stages, then the lip trees, refine the chosen candidate only (lips the trees
  // cannot place keep the 68-point trees' lips).
  const std::size_t g = m.global_stages();
  if (!align_from(img, m, g, m.stages.size() - g, align_scratch, shape)) return;
  const Shape68 before_lips = shape;
  // (On failure the shape is left as it was.)
  (void)lip_fit(img, m, align_scratch, shape, c.align_lip_start);
  if (!face_from_shape(img, shape, r)) return;
  r.track_shape = to_image_frame(before_lips);

  const ShapePoints d = derive(shape);
  auto inside = [&](const PointF& p) {
    return p.x >= 0.0 && p.y >= 0.0 && p.x < img.width && p.y < img.height;
  };
  // Nostrils out of the frame: no nostrils (and so no mouth to feed).
  if (!inside(d.nostril_left) || !inside(d.nostril_right)) {
    r.reason = Reason::no_nostril_pair;
    return;
  }
  nostrils_from_shape(d, r);
  // Step 9: the eyes come close to the nostrils (the face turned down). (The thesis's other
  // cue, nostrils low in the skin rectangle, said "head down" on 8 % of upright real faces
  // with these points: measured with `evaluate --fold 0/2`, not used.)
  if (r.h_nose_px < c.head_down_h_nose_frac * r.face.height) {
    r.head_down = true;
    r.reason = Reason::head_down;
    return;
  }

  // The mouth out of the frame: not reported (reason mouth_closed: no usable mouth).
  if (!inside(d.mouth)) {
    r.reason = Reason::mouth_closed;
    return;
  }
  r.mouth_found = true;
  r.mouth_centre = to_image_frame(d.mouth);
  {
    Bounds mb;  // the outer lips
    for (std::size_t k = lm::kMouthFirst; k <= lm::kOuterLipLast; ++k) mb.add(shape[k]);
    r.mouth_box = mb.pixels();
  }
  const MouthReading mouth = mouth_reading(img, m, shape, align_scratch);
  r.open_score = mouth.open_score;
  r.opening = mouth.opening;
  const bool score_open =
      std::isfinite(r.open_score) && r.open_score > m.open_threshold + c.align_open_margin;
  bool dark_open = false;
  RectI skin_face;
  if (c.align_open_rule != 0) {
    const Blob sp = skin_pass(img, frame_skin, r.coarse_face, skin_mask);
    const double s = img.width / 640.0;
    r.face_skin_px = sp.area;
    if (sp.area >= std::max(1.0, c.min_face_skin_px_at_640 * s * s)) {
      skin_face = face_rectangle(sp.sum_x / sp.area, sp.sum_y / sp.area, sp.area, c.face_aspect_w,
                                 c.face_aspect_h, img.width, img.height);
      r.skin_median_r = skin_median_r(img, r.coarse_face, skin_mask,
                                      std::max(1, static_cast<int>(std::lround(4 * s))));
    }
  }
  if (c.align_open_rule != 0 && !skin_face.empty() && r.skin_median_r > 0) {
    // The thesis's step 7-8 inside the mouth the points give: a rectangle along the mouth
    // corners, 1.2 x their distance wide and 0.8 x high, the largest dark component (the
    // rectangle in the image frame, where the thesis's steps sample).
    const PointF ml = shape[lm::kMouthCornerLeft], mr = shape[lm::kMouthCornerRight];
    const double mw = std::hypot(mr.x - ml.x, mr.y - ml.y);
    r.mouth_searched = true;
    r.mouth_search = {r.mouth_centre, 1.2 * mw, 0.8 * mw, std::atan2(mr.y - ml.y, mr.x - ml.x)};
    const Grid mg = grid_of(r.mouth_search, img);
    if (mg.cols >= 1 && mg.rows >= 1) {
      const int tm = std::clamp(static_cast<int>(std::lround(c.mouth_dark_ratio * r.skin_median_r)),
                                c.nostril_t_min, c.nostril_t_max);
      const Blob* blob = largest_dark(img, r.mouth_search, tm, mg);
      const int best_area = blob ? blob->area : 0;
      r.mouth_area_px = best_area;
      r.mouth_area_norm = static_cast<double>(best_area) / skin_face.area();
      dark_open = r.mouth_area_norm > c.mouth_open_area_frac;
    }
  }
  switch (c.align_open_rule) {
    case 1:
      r.mouth_open = dark_open;
      break;
    case 2:
      r.mouth_open = dark_open && score_open;
      break;
    case 3:
      r.mouth_open = dark_open || score_open;
      break;
    default:
      r.mouth_open = score_open;
  }
  if (c.align_open_gap > 0.0) r.mouth_open = open_by_opening(c, m, r.opening, before_lips);
  r.reason = r.mouth_open ? Reason::ok : Reason::mouth_closed;
}

// Eyes (optional, not in the thesis's text): two dark blobs (pupil / iris) in a band above
// the nostrils, turned with the nostril axis, one each side of the perpendicular bisector,
// level and symmetric. The band spans 0.3 .. 1.6 estimated h_nose above the nostril centre and
// +-1.2 h_nose across. Found eyes give h_nose = the distance from the eye midpoint to the
// nostril centre along the bisector, kept only within 0.3 .. 1.8 of the estimate.
void Detector::Impl::search_eyes(const RgbView& img, DetectionResult& r) {
  const double h = r.h_nose_px;
  const double ang =
      std::atan2(r.nostril_right.y - r.nostril_left.y, r.nostril_right.x - r.nostril_left.x);
  const double nx = -std::sin(ang), ny = std::cos(ang);  // downward perpendicular
  const double mid_v = -(0.3 + 1.6) / 2.0 * h;
  const RotatedRectF band{
      {r.nostril_centre.x + nx * mid_v, r.nostril_centre.y + ny * mid_v}, 2.4 * h, 1.3 * h, ang};
  const auto [cols, rows] = grid_of(band, img);
  if (cols < 3 || rows < 3) return;
  sample_dark_rotated(img, band, r.dark_threshold, cols, rows, mouth_mask);
  mouth_labeler.label(mouth_mask, cols, rows);
  const double face_area = static_cast<double>(r.face.area());
  const double amin = std::max(4.0, 0.0003 * face_area), amax = 0.012 * face_area;
  const auto blobs = mouth_labeler.blobs();
  double best = 1e300;
  int bl = -1, br = -1;
  for (std::size_t i = 0; i < blobs.size(); ++i) {
    const Blob& a = blobs[i];
    if (a.touches_border || a.area < amin || a.area > amax) continue;
    const double ar_a = static_cast<double>(a.x1 - a.x0 + 1) / (a.y1 - a.y0 + 1);
    if (!(ar_a > 1.0 / 3.0 && ar_a < 3.0)) continue;
    const double ua = a.sum_x / a.area + 0.5 - cols / 2.0, va = a.sum_y / a.area;
    if (ua >= 0) continue;  // a: the image-left eye
    for (std::size_t j = 0; j < blobs.size(); ++j) {
      const Blob& b = blobs[j];
      if (b.touches_border || b.area < amin || b.area > amax) continue;
      const double ar_b = static_cast<double>(b.x1 - b.x0 + 1) / (b.y1 - b.y0 + 1);
      if (!(ar_b > 1.0 / 3.0 && ar_b < 3.0)) continue;
      const double ub = b.sum_x / b.area + 0.5 - cols / 2.0, vb = b.sum_y / b.area;
      if (ub <= 0) continue;
      const double level = std::abs(va - vb), sym = std::abs(ua + ub);
      const double ratio = static_cast<double>(a.area) / b.area;
      if (level > 0.3 * h || sym > 0.4 * h || ratio < 1.0 / 3.0 || ratio > 3.0) continue;
      const double score = level + sym;
      if (score < best) {
        best = score;
        bl = static_cast<int>(i);
        br = static_cast<int>(j);
      }
    }
  }
  if (bl < 0) return;
  const Blob& a = blobs[static_cast<std::size_t>(bl)];
  const Blob& b = blobs[static_cast<std::size_t>(br)];
  const PointF el =
      rotated_to_image(band, cols, rows, a.sum_x / a.area + 0.5, a.sum_y / a.area + 0.5);
  const PointF er =
      rotated_to_image(band, cols, rows, b.sum_x / b.area + 0.5, b.sum_y / b.area + 0.5);
  const double h_eyes = (r.nostril_centre.x - (el.x + er.x) / 2.0) * nx +
                        (r.nostril_centre.y - (el.y + er.y) / 2.0) * ny;
  if (!(h_eyes > 0.3 * h && h_eyes < 1.8 * h)) return;
  r.eyes_found = true;
  r.eye_left = el;
  r.eye_right = er;
  r.h_nose_px = h_eyes;
  r.h_nose_from_eyes = true;
}

void Detector::Impl::run(const RgbView& img, DetectionResult& r, const FaceTrack* track) {
  have_weak = false;
  search_best_score = std::nan("");
  search(img, r, track);
  if (r.shape_found || track == nullptr || !track->has_face || model == nullptr) return;
  // The search's best candidate, where the tracked face was, counts as the tracked points do:
  // the better of the two, on the looser bar, for a while.
  const Shape68 previous = to_align_frame(track->shape);
  if ((!have_weak || search_best_score > weak_score) &&
      same_place(model->window_of(previous), model->window_of(search_best_shape))) {
    have_weak = true;
    weak_shape = search_best_shape;
    weak_score = search_best_score;
  }
  const double pass = model->face_threshold + cfg.align_face_margin;
  if (!have_weak || track->weak_frames >= cfg.track_keep_frames ||
      !(weak_score > pass + cfg.track_keep_margin))
    return;
  const DetectionResult searched = r;
  r = grid_result(img, searched.block_px);
  if (take_tracked(img, previous, weak_shape, weak_score, r)) {
    r.kept_weak = true;
  } else {
    r = searched;
  }
}

void Detector::Impl::search(const RgbView& img, DetectionResult& r, const FaceTrack* track) {
  r = DetectionResult{};
  profile_len = 0;
  r.reason = Reason::bad_input;
  if (!img.valid()) return;
  const DetectorConfig& c = cfg;
  const int B = block_size_for(img.width, c.block_px_at_640);
  r = grid_result(img, B);  // reason still bad_input
  if (r.grid_cols < 3 || r.grid_rows < 3) return;
  reserve(img.width, img.height);  // no-op once warm for this size

  // Exposure normalisation darkens the frame by one gain; applied to the rule's limits
  // instead of the pixels (the same answer, and the SIMD kernels stay in use).
  frame_skin =
      c.normalise_exposure ? skin.scaled_for_gain(exposure_gain(img, B, c.normalise_target)) : skin;

  // A stream with a face in the previous frame: its points first (no mosaic, no search).
  const bool tracking = track != nullptr && model != nullptr && c.track_faces;
  if (tracking && track->has_face) {
    if (run_tracked(img, *track, r)) return;
    r = grid_result(img, B);  // lost: the full search, over the whole scan
  }
  // Nothing tracked for a while: the scan a slice at a time.
  const int slices =
      tracking && !track->has_face && track->frames_without_face > c.track_slice_after
          ? c.track_scan_slices
          : 1;
  const int slice = slices > 1 ? track->frames_without_face % slices : 0;
  auto aligned = [&](std::span<const Blob> comps) {
    if (slices > 1)
      run_idle(img, comps, r, slice, slices);
    else
      run_aligned(img, comps, r);
  };

  // Steps 2-3: mosaic, skin rule, 3x3 smoothing, largest component.
  const int cols = r.grid_cols, rows = r.grid_rows;
  if (c.skin_sum_min_frac > 0.0)  // brightness floor relative to this frame's exposure
    frame_skin.sum_min =
        static_cast<int>(std::lround(c.skin_sum_min_frac * mosaic_sum_quantile(img, B, 0.95)));
  r.skin_blocks = mosaic_skin(img, frame_skin, B, cols, rows, grid_skin);
  if (r.skin_blocks == 0) {
    r.reason = Reason::no_skin;
    if (model && c.align_search_scales > 0) aligned({});  // the scan needs no skin
    return;
  }
  smooth3x3(grid_skin, cols, rows, c.smooth_min_count, grid_smooth);
  std::array<Blob, kMaxFaceCandidates> comps{};
  const int ncomp = largest_components(
      grid_smooth, cols, rows, grid_labels, grid_stack,
      std::span<Blob>(comps.data(), static_cast<std::size_t>(c.face_candidates)));
  if (c.face_centre_weight > 0.0 && ncomp > 1) {
    // Rank by area / (1 + weight * (distance of the centroid from the frame centre / half the
    // frame width)^2); stable: equal scores keep the size order.
    auto score = [&](const Blob& b) {
      if (b.area < c.min_face_blocks) return -1.0;
      const double dx = (b.sum_x / b.area + 0.5) / cols - 0.5;
      const double dy = ((b.sum_y / b.area + 0.5) / rows - 0.5) * rows / cols;
      return b.area / (1.0 + c.face_centre_weight * 4.0 * (dx * dx + dy * dy));
    };
    std::stable_sort(comps.begin(), comps.begin() + ncomp,
                     [&](const Blob& a, const Blob& b) { return score(a) > score(b); });
  }
  r.face_blocks = comps[0].area;
  r.reason = Reason::no_face;
  if (model && (comps[0].area >= c.min_face_blocks || c.align_search_scales > 0)) {
    aligned(std::span<const Blob>(comps.data(), static_cast<std::size_t>(ncomp)));
    return;
  }
  if (comps[0].area < c.min_face_blocks) return;
  if (ncomp == 1 && !c.face_requires_nostrils) {
    from_component(img, comps[0], r);  // the thesis: the largest component only
    return;
  }
  // Try the components largest first; the first with a nostril pair is the face.
  const DetectionResult base = r;
  for (int k = 0; k < ncomp; ++k) {
    if (comps[static_cast<std::size_t>(k)].area < c.min_face_blocks) continue;
    if (k > 0) r = base;
    from_component(img, comps[static_cast<std::size_t>(k)], r);
    r.face_blocks = comps[static_cast<std::size_t>(k)].area;
    if (r.nostrils_found) return;
  }
  // None: report the largest component's attempt (diagnostics), without a face when a face
  // needs nostrils.
  if (ncomp > 1) {
    r = base;
    from_component(img, comps[0], r);
  }
  if (c.face_requires_nostrils && !r.nostrils_found && r.face_found) {
    r.face_found = false;
    r.reason = Reason::no_face;
  }
}

// Step 4: 4:3 rectangle from the component (block centres), then the per-pixel second pass.
bool Detector::Impl::face_from_component(const RgbView& img, const Blob& comp, DetectionResult& r) {
  const DetectorConfig& c = cfg;
  const double s = img.width / 640.0;
  const int B = r.block_px;
  r.coarse_face = component_rectangle(img, comp, B, r.coarse_centroid);
  if (r.coarse_face.empty()) return false;
  const Blob sp = skin_pass(img, frame_skin, r.coarse_face, skin_mask);
  r.face_skin_px = sp.area;
  const double min_skin = std::max(1.0, c.min_face_skin_px_at_640 * s * s);
  if (sp.area < min_skin) return false;
  r.face_centroid = {sp.sum_x / sp.area, sp.sum_y / sp.area};
  r.face = face_rectangle(r.face_centroid.x, r.face_centroid.y, sp.area, c.face_aspect_w,
                          c.face_aspect_h, img.width, img.height);
  if (r.face.width < 3 || r.face.height < 3) return false;
  r.face_found = true;
  const int step = std::max(1, static_cast<int>(std::lround(4 * s)));
  r.skin_median_r = skin_median_r(img, r.coarse_face, skin_mask, step);
  return true;
}

// Step 6, the dark mask: the search rectangle (the face, or the band of the nostrils), its
// threshold t (r.dark_threshold) and the mask in `dark`.
RectI Detector::Impl::nostril_dark_mask(const RgbView& img, DetectionResult& r) {
  const DetectorConfig& c = cfg;
  const double s = img.width / 640.0;
  RectI nrect = r.face;  // where dark components are searched
  if (c.nostril_t_quantile > 0.0 || c.nostril_local_ratio > 0.0) {
    const int bw = std::max(3, static_cast<int>(std::lround(c.nostril_band_width * r.face.width)));
    const int y0 = static_cast<int>(std::lround(c.nostril_band_top * r.face.height));
    const int y1 = static_cast<int>(std::lround(c.nostril_band_bottom * r.face.height));
    nrect = {r.face.x + (r.face.width - bw) / 2, r.face.y + y0, bw, std::max(3, y1 - y0)};
    nrect.width = std::min(nrect.width, r.face.x + r.face.width - nrect.x);
    nrect.height = std::min(nrect.height, r.face.y + r.face.height - nrect.y);
    const int qstep = std::max(1, static_cast<int>(std::lround(2 * s)));
    // (with the local rule alone, t is only a diagnostic: the band's median R)
    const double q = c.nostril_t_quantile > 0.0 ? c.nostril_t_quantile : 0.5;
    r.dark_threshold =
        std::clamp(1 + quantile_r(img, nrect, q, qstep), c.nostril_t_min, c.nostril_t_max);
  } else {
    r.dark_threshold =
        std::clamp(static_cast<int>(std::lround(c.nostril_dark_ratio * r.skin_median_r)),
                   c.nostril_t_min, c.nostril_t_max);
  }
  if (c.nostril_local_ratio > 0.0) {
    const int rad =
        std::max(1, static_cast<int>(std::lround(c.nostril_local_radius_face_frac * r.face.width)));
    local_dark_mask(img, nrect, rad, c.nostril_local_ratio, integral, dark);
  } else {
    dark_mask(img, nrect, r.dark_threshold, dark);
  }
  return nrect;
}

// Step 6, the pair: labelling, filters and pair score over the mask of nrect.
bool Detector::Impl::choose_nostrils(const RgbView& img, const RectI& nrect, DetectionResult& r) {
  const DetectorConfig& c = cfg;
  const double s = img.width / 640.0;
  nostril_labeler.label(dark, nrect.width, nrect.height);
  const double s2 = s * s;
  const int amin = std::max(1, static_cast<int>(std::lround(c.nostril_area_min_at_640 * s2)));
  const double face_area = static_cast<double>(r.face.area());
  const int amax = std::max(
      amin, static_cast<int>(std::lround(std::max(c.nostril_area_max_at_640 * s2,
                                                  c.nostril_area_max_face_frac * face_area))));
  const double dmax =
      std::max(c.pair_distance_max_at_640 * s, c.pair_distance_max_face_frac * r.face.width);
  r.candidate_count = filter_nostril_candidates(
      nostril_labeler.blobs(), nrect, c.nostril_drop_border, amin, amax, c.nostril_aspect_min,
      c.nostril_aspect_max, r.candidates, &r.candidates_dropped);
  PairChoice pc;
  const std::span<const NostrilCandidate> cands(r.candidates.data(),
                                                static_cast<std::size_t>(r.candidate_count));
  PairRules rules;
  rules.area_ratio_min = c.pair_area_ratio_min;
  rules.area_ratio_max = c.pair_area_ratio_max;
  rules.slope_max = c.pair_slope_max;
  rules.distance_max = dmax;
  rules.slope_weight = c.pair_slope_weight;
  rules.position_weight = c.pair_position_weight;
  rules.expected = {r.face.x + r.face.width / 2.0,
                    r.face.y + c.pair_expected_y_frac * r.face.height};
  if (!choose_nostril_pair(cands, std::span<const float>(profile.data(), profile_len), r.face,
                           rules, pc))
    return false;
  r.nostrils_found = true;
  r.pair_first = pc.first;
  r.pair_second = pc.second;
  r.pair_score = pc.score;
  r.pair_slope = pc.slope;
  r.pair_distance_px = pc.distance;
  r.nostril_left = r.candidates[static_cast<std::size_t>(pc.first)].centroid;
  r.nostril_right = r.candidates[static_cast<std::size_t>(pc.second)].centroid;
  r.nostril_centre = {(r.nostril_left.x + r.nostril_right.x) / 2.0,
                      (r.nostril_left.y + r.nostril_right.y) / 2.0};
  return true;
}

// Steps 7-8: the mouth search rectangle under the nostrils, its largest dark component, open
// or closed.
void Detector::Impl::find_mouth(const RgbView& img, DetectionResult& r) {
  const DetectorConfig& c = cfg;
  const double s = img.width / 640.0;
  // Step 7: mouth search rectangle on the perpendicular bisector, largest dark component.
  r.mouth_searched = true;
  r.mouth_search = mouth_search_rect(r.nostril_left, r.nostril_right, r.h_nose_px,
                                     c.mouth_w_over_h_nose, c.mouth_h_under_over_h_nose,
                                     c.mouth_alpha_px_at_640 * s, c.mouth_beta_px_at_640 * s);
  const Grid g = grid_of(r.mouth_search, img);
  const int mcols = g.cols, mrows = g.rows;
  r.reason = Reason::mouth_closed;
  if (mcols < 1 || mrows < 1) return;
  const int tm =
      std::clamp(c.mouth_t_quantile > 0.0
                     ? 1 + quantile_r_rotated(img, r.mouth_search, mcols, mrows, c.mouth_t_quantile)
                     : static_cast<int>(std::lround(c.mouth_dark_ratio * r.skin_median_r)),
                 c.nostril_t_min, c.nostril_t_max);
  const Blob* best = largest_dark(img, r.mouth_search, tm, g);
  if (!best) return;
  r.mouth_found = true;
  r.mouth_area_px = best->area;
  r.mouth_centre = rotated_to_image(r.mouth_search, mcols, mrows, best->sum_x / best->area + 0.5,
                                    best->sum_y / best->area + 0.5);
  {
    // Axis-aligned image box of the component's (rotated) box.
    Bounds mb;
    const double us[2] = {static_cast<double>(best->x0), best->x1 + 1.0};
    const double vs[2] = {static_cast<double>(best->y0), best->y1 + 1.0};
    for (double u : us)
      for (double v : vs) mb.add(rotated_to_image(r.mouth_search, mcols, mrows, u, v));
    r.mouth_box = mb.pixels();
  }
  r.mouth_area_norm = static_cast<double>(r.mouth_area_px) / r.face.area();

  // Step 8: open when the normalised area exceeds the threshold.
  if (c.mouth_open_aspect > 0.0) {
    const double mh = best->y1 - best->y0 + 1.0, mw = best->x1 - best->x0 + 1.0;
    r.mouth_open = mh / mw > c.mouth_open_aspect;
  } else {
    r.mouth_open = r.mouth_area_norm > c.mouth_open_area_frac;
  }
  r.reason = r.mouth_open ? Reason::ok : Reason::mouth_closed;
}

void Detector::Impl::from_component(const RgbView& img, const Blob& comp, DetectionResult& r) {
  const DetectorConfig& c = cfg;
  r.reason = Reason::no_face;
  if (!face_from_component(img, comp, r)) return;

  // Step 5: row profile over the final face rectangle.
  const int n =
      std::max(1, static_cast<int>(std::lround(c.profile_half_window_frac * r.face.height)));
  detail::row_profile(img, frame_skin, r.face, r.coarse_face, skin_mask, n, profile_raw, profile);
  profile_len = static_cast<std::size_t>(r.face.height);

  // Step 6: nostrils: dark mask, labelling, filters, pair score.
  r.reason = Reason::no_nostril_pair;
  const RectI nrect = nostril_dark_mask(img, r);
  if (!choose_nostrils(img, nrect, r)) return;

  // h_nose: from the eyes when asked for and found, else estimated from the face height.
  r.h_nose_px = c.h_nose_over_face_height * r.face.height;
  if (c.eye_search) search_eyes(img, r);

  // Step 9 (checked before the mouth: a hanging head reports no mouth at all).
  const double ny_frac = (r.nostril_centre.y - r.face.y) / r.face.height;
  if (ny_frac > c.head_down_nostril_y_frac ||
      (r.eyes_found && r.h_nose_px < c.head_down_h_nose_frac * r.face.height)) {
    r.head_down = true;
    r.reason = Reason::head_down;
    return;
  }
  find_mouth(img, r);
}

Detector::Detector(const DetectorConfig& config) {
  config.validate();
  impl_ = std::make_unique<Impl>(config);
}
Detector::~Detector() = default;
Detector::Detector(Detector&&) noexcept = default;
Detector& Detector::operator=(Detector&&) noexcept = default;

std::unique_ptr<Detector> Detector::create(const DetectorConfig& config) {
  return std::make_unique<Detector>(config);
}

const DetectionResult& Detector::detect(const RgbView& image) {
  impl_->run(image, impl_->result);
  return impl_->result;
}

void Detector::detect(const RgbView& image, DetectionResult& out) { impl_->run(image, out); }

void Detector::detect(const RgbView& image, const FaceTrack& track, DetectionResult& out) {
  impl_->run(image, out, &track);
}

FaceTrack next_track(const DetectionResult& r, const FaceTrack& previous) noexcept {
  FaceTrack t;
  if (r.shape_found) {
    t.has_face = true;
    t.shape = r.track_shape;
    t.weak_frames = r.kept_weak && previous.weak_frames < (1 << 30) ? previous.weak_frames + 1 : 0;
    return t;
  }
  t.frames_without_face = previous.has_face || previous.frames_without_face >= (1 << 30)
                              ? 1
                              : previous.frames_without_face + 1;
  return t;
}

void Detector::reserve(int width, int height) {
  if (width > 0 && height > 0) impl_->reserve(width, height);
}

const DetectorConfig& Detector::config() const noexcept { return impl_->cfg; }

std::span<const float> Detector::row_profile() const noexcept {
  return {impl_->profile.data(), impl_->profile_len};
}

}  // namespace mealassist::vision
