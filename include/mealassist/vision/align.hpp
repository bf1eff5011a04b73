// Learned face alignment (not in the thesis; the default preset's face, nostril and mouth
// stage): a cascade of linear regressions from a small gradient-histogram descriptor of a
// square window to the 68 face points (the iBUG 300-W markup), started from the thesis's skin
// rectangle, then a linear face / not-face score and a linear open / closed score on the
// mouth. Pure and allocation-free per frame; the numbers come from `mealassist train`.
//
//   AlignModel m = AlignModel::parse(bytes);          // validated
//   AlignScratch s; s.reserve(m);
//   Shape68 pts; align(view, m, m.initial_window(rect), s, pts);
//   double face = face_score(view, m, pts, s);       // > m.face_threshold: a face
//
// Coordinates: every point, window and shape of this header is in the alignment's own frame,
// in which pixel (x, y) has its centre at (x + 0.5, y + 0.5) (the frame the model's numbers
// were trained in: src/eval/train.cpp moves the truth there). The Detector converts at its
// boundary with to_image_frame() / to_align_frame(), so that DetectionResult and FaceTrack
// are in geometry.hpp's frame (centre at (x, y), as in OpenCV).
#pragma once

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <span>
#include <vector>

#include "mealassist/vision/geometry.hpp"
#include "mealassist/vision/image_view.hpp"

namespace mealassist::vision {

inline constexpr int kShapePoints = 68;
using Shape68 = std::array<PointF, kShapePoints>;
/// The lip trees' points: the 20 mouth points 48..67 of the 68.
inline constexpr int kLipFirst = 48;
inline constexpr int kLipPoints = 20;

/// Where the alignment's frame puts the centre of pixel (0, 0): at (0.5, 0.5).
inline constexpr double kAlignPixelCentre = 0.5;
/// A point of the alignment's frame in geometry.hpp's image frame (centres at integers).
inline constexpr PointF to_image_frame(PointF p) noexcept {
  return {p.x - kAlignPixelCentre, p.y - kAlignPixelCentre};
}
/// A point of the image frame in the alignment's frame.
inline constexpr PointF to_align_frame(PointF p) noexcept {
  return {p.x + kAlignPixelCentre, p.y + kAlignPixelCentre};
}
/// The same for the 68 points of a shape (to_image_frame: the Detector's output; to_align_frame:
/// a FaceTrack's points on their way back in).
inline Shape68 to_image_frame(const Shape68& s) noexcept {
  Shape68 out;
  for (std::size_t k = 0; k < s.size(); ++k) {
    out[k] = to_image_frame(s[k]);
  }
  return out;
}
inline Shape68 to_align_frame(const Shape68& s) noexcept {
  Shape68 out;
  for (std::size_t k = 0; k < s.size(); ++k) {
    out[k] = to_align_frame(s[k]);
  }
  return out;
}

/// A square window in pixels (the alignment's frame).
struct Window {
  double cx = 0.0, cy = 0.0;  ///< centre
  double side = 0.0;          ///< side length
};

/// Descriptor layout: an n x n grey sample grid over the window, cells of `cell` x `cell`
/// samples, `bins` unsigned gradient-orientation bins per cell (normalised by the energy of the
/// 3 x 3 neighbouring cells, clipped at 0.3) plus each cell's mean grey as a z-score over the
/// window. Length (n / cell)^2 * (bins + 1).
struct HogSpec {
  int patch = 32;
  int cell = 4;
  int bins = 9;
  int cells() const noexcept { return patch / cell; }
  int length() const noexcept { return cells() * cells() * (bins + 1); }
};

/// A model's array of numbers: owned, or borrowed from read-only bytes that outlive every
/// copy (the built-in model's: read in place, not copied into private memory). Reads see
/// either alike; edit() makes it owned first, so an edit never writes the borrowed bytes nor
/// is lost.
template <class T>
class ModelArray {
 public:
  using value_type = T;
  using const_iterator = typename std::span<const T>::iterator;
  ModelArray() = default;
  ModelArray(std::vector<T> values) : own_(std::move(values)) {}  // NOLINT: implicit on purpose
  ModelArray(std::initializer_list<T> values) : own_(values) {}
  static ModelArray borrow(std::span<const T> values) {
    ModelArray a;
    a.borrowed_ = values;
    a.is_borrowed_ = true;
    return a;
  }
  std::span<const T> view() const noexcept {
    return is_borrowed_ ? borrowed_ : std::span<const T>(own_);
  }
  bool borrowed() const noexcept { return is_borrowed_; }
  std::size_t size() const noexcept { return view().size(); }
  bool empty() const noexcept { return view().empty(); }
  const T* data() const noexcept { return view().data(); }
  const T& operator[](std::size_t i) const noexcept { return view()[i]; }
  const T& back() const noexcept { return view().back(); }
  auto begin() const noexcept { return view().begin(); }
  auto end() const noexcept { return view().end(); }
  /// The values to change (copied out of the borrowed bytes first, when borrowed).
  std::vector<T>& edit() {
    if (is_borrowed_) {
      own_.assign(borrowed_.begin(), borrowed_.end());
      borrowed_ = {};
      is_borrowed_ = false;
    }
    return own_;
  }
  friend bool operator==(const ModelArray& a, const ModelArray& b) {
    const std::span<const T> x = a.view(), y = b.view();
    return x.size() == y.size() && std::equal(x.begin(), x.end(), y.begin());
  }

 private:
  std::vector<T> own_;
  std::span<const T> borrowed_;
  bool is_borrowed_ = false;
};

/// A linear map y = W^T [x; 1]: `rows` = input length + 1 (last row = bias), `cols` outputs,
/// row-major.
struct LinearMap {
  int rows = 0, cols = 0;
  ModelArray<float> w;  ///< rows x cols weights, the last row the bias
  /// y (size cols) from x (size rows - 1).
  void apply(std::span<const float> x, std::span<float> y) const noexcept;
  /// A single output (cols == 1).
  double apply1(std::span<const float> x) const noexcept;
};

/// One level of an ensemble of regression trees (Kazemi & Sullivan 2014, the form dlib's
/// shape_predictor uses): `pool` feature pixels, each a landmark (anchor) plus an offset in
/// the mean shape's normalised units, turned and scaled with the current shape; `trees` full
/// binary trees of `depth` levels whose splits compare two pixels' grey difference with a
/// threshold and whose leaves add 2 x points offsets (x0, y0, x1, ...) to the normalised shape
/// (136 for the 68-point trees, 40 for the lip trees).
struct ErtSplit {
  std::uint16_t a = 0, b = 0;  ///< feature pixel indices (< pool)
  float thresh = 0.0f;         ///< go left when grey(a) - grey(b) > thresh
  /// The child of `node` (breadth-first numbering) that the grey values `f` go to.
  std::size_t child(std::size_t node, const float* f) const noexcept {
    return f[a] - f[b] > thresh ? 2 * node + 1 : 2 * node + 2;
  }
};
struct ErtLevel {
  std::vector<std::uint8_t> anchor;  ///< per feature pixel: landmark 0..points - 1
  std::vector<PointF> delta;         ///< per feature pixel: offset from the anchor
  int depth = 0;                     ///< splits per tree 2^depth - 1, leaves 2^depth
  std::vector<ErtSplit> splits;      ///< trees x (2^depth - 1), breadth-first
  /// trees x 2^depth leaves of leaf_length() numbers, each leaf_scale x an int16 (half the
  /// memory of floats): the offsets themselves, or with a basis their coefficients.
  ModelArray<std::int16_t> leaves;
  float leaf_scale = 1.0f;
  /// The leaves' basis (file version 9; empty: none): `components` rows of the offsets'
  /// length, row-major. With it a leaf holds `components` coefficients, and the level's
  /// offsets are the sum of its reached leaves' coefficients times the basis: the trees then
  /// read a few times fewer bytes per frame (eval::compress_leaves makes it from the leaves).
  int components = 0;
  std::vector<float> basis;
  std::size_t pool() const noexcept { return anchor.size(); }
  std::size_t trees() const noexcept;
  /// Numbers per leaf: `components` with a basis, else `offsets` (the offsets' length).
  std::size_t leaf_length(std::size_t offsets) const noexcept {
    return components > 0 ? static_cast<std::size_t>(components) : offsets;
  }
  /// The leaf (0 .. 2^depth - 1) of tree `tree` that the feature pixels' grey values `f` reach.
  std::size_t reached_leaf(std::size_t tree, const float* f) const noexcept;
  /// Sets leaves / leaf_scale from float offsets (scale = the largest |value| / 32767).
  void set_leaves(std::span<const float> values);
  float leaf(std::size_t i) const noexcept { return leaf_scale * static_cast<float>(leaves[i]); }
};

struct AlignModel {
  HogSpec face_spec;
  /// The window of a shape: centred on the mean of its points, side = window_scale x the RMS
  /// distance of the points from that mean.
  double window_scale = 2.5;
  /// The first window from the thesis's coarse skin rectangle (x, y, w, h):
  /// centre (x + w (0.5 + init_dx), y + h (0.5 + init_dy)), side init_side x w.
  double init_dx = 0.0, init_dy = 0.0, init_side = 1.0;
  /// Mean shape in window units: point = centre + mean_shape * side.
  std::array<PointF, kShapePoints> mean_shape{};
  /// One regression per stage: descriptor -> point offsets (x0, y0, x1, ...) / side of the
  /// shape's window. A global stage reads the window's descriptor; a local stage reads one
  /// local_spec descriptor per local point, on a square of side local_scale x the window's
  /// side centred on the point, concatenated.
  std::vector<LinearMap> stages;
  std::vector<std::uint8_t> stage_local;  ///< per stage: 0 global, 1 local
  HogSpec local_spec{16, 4, 9};
  double local_scale = 0.25;
  std::vector<int> local_points;  ///< indices 0..67
  /// Face score on the final shape's window (and, with face_parts, on four squares of side
  /// part_scale x the window's side at the two eyes, the nose and the mouth, each a
  /// part_spec descriptor, concatenated after it): > face_threshold is a face.
  int face_parts = 0;
  HogSpec part_spec{16, 4, 9};
  double part_scale = 0.3;
  LinearMap face;
  double face_threshold = 0.0;
  /// Open score on the mouth window (centre = mean of points 48..67, side = mouth_scale x
  /// the corner distance |p48 - p54|): > open_threshold is open. With open_shape (format
  /// version 4) its input also has the kOpenShapeFeatures of open_descriptor() after the
  /// window's descriptor.
  HogSpec mouth_spec{16, 4, 9};
  double mouth_scale = 1.6;
  int open_shape = 0;
  LinearMap open;
  double open_threshold = 0.0;
  /// The tree cascade (when not empty it runs after the global linear stages, from the window
  /// of their shape): that window's square (corner (cx - side / 2, cy - side / 2), size side)
  /// is the unit square of the normalised shape; `ert_mean` is the trees' first shape in those
  /// units (the linear stages' shape gives only the window).
  std::array<PointF, kShapePoints> ert_mean{};
  std::vector<ErtLevel> ert;
  /// The scan's gates (format version 5; empty: none), a cascade: gate k is a linear score on
  /// the input of global stage k (the descriptor that stage reads anyway), and the detector's
  /// scan stops aligning a window at the first gate it scores <= scan_gate_threshold[k] on.
  /// Trained on the training crops' own scan windows (eval/train.hpp, TrainOptions::scan_gates).
  std::vector<LinearMap> scan_gate;
  std::vector<double> scan_gate_threshold;
  bool has_scan_gate() const noexcept { return !scan_gate.empty(); }
  /// The opening regressor (format version 6; empty: none): a correction to the points' own
  /// inner-lip gap / mouth width (derive()'s gap_ratio), a linear map of opening_descriptor():
  /// an opening_spec descriptor of the square of side opening_scale x the corner distance
  /// centred on the inner lips (mean of points 60..67), then the kOpenShapeFeatures. Trained
  /// on human 68-point annotations' ratio (eval/train.hpp); mouth_reading() applies it.
  HogSpec opening_spec{32, 4, 9};
  double opening_scale = 1.0;
  LinearMap opening;
  bool has_opening() const noexcept { return opening.rows > 0; }
  /// The lip trees (format version 7; empty: none): a second tree cascade on the 20 mouth
  /// points alone, run on the chosen face after the local stages (lip_fit()), on the square
  /// centred on the 20 points' mean with side lip_scale x the corner distance |p48 - p54|: its
  /// unit square is the normalised shape, `lip_mean` the trees' first shape, their anchors
  /// index the 20 points. The lips at mouth resolution, where the 68-point trees see the whole
  /// face. Trained with dlib's trainer on the windows the trained model's own points give.
  double lip_scale = 1.6;
  std::array<PointF, kLipPoints> lip_mean{};
  std::vector<ErtLevel> lips;
  bool has_lips() const noexcept { return !lips.empty(); }
  /// The opening trees (format version 8; no trees: none): a boosted ensemble of regression
  /// trees whose leaves add one number each to the opening (mouth_reading(), after the
  /// regressor's correction). Their feature pixels are anchored on the kOpeningAnchors of
  /// opening_anchor() with offsets in the mouth's frame (unit the corner distance |p48 - p54|,
  /// x along p48 -> p54); their splits compare two pixels' grey difference with a threshold, as
  /// the other trees'; one leaf value per leaf. They read the mouth's pixels (the dark gap, the
  /// teeth) where the regressor reads a gradient descriptor. Their sum is added up to
  /// opening_tree_raise at most (0: they can only lower the opening, never open a mouth the
  /// points and the regressor read closed; a false "open" sends the spoon); lowering is not
  /// limited.
  ErtLevel opening_trees;
  double opening_tree_raise = 0.0;
  bool has_opening_trees() const noexcept { return !opening_trees.splits.empty(); }

  /// The leading global stages (the face score is taken after them, on every candidate; the
  /// local stages then refine the chosen one).
  std::size_t global_stages() const noexcept;
  Window initial_window(const RectI& coarse) const noexcept;
  Window window_of(const Shape68& s) const noexcept;

  /// Reads the binary format written by serialize(); throws mealassist::ConfigError naming
  /// what is wrong (bad magic, version, sizes, non-finite numbers, truncation).
  static AlignModel parse(std::span<const std::byte> bytes);
  /// The binary format, in the current version (9), or in version 8 for programs that read
  /// only up to it (a model with leaf bases cannot be written so: ConfigError).
  std::vector<std::byte> serialize(int version = 9) const;
  /// Throws ConfigError when the model is inconsistent (matrix sizes against the descriptor
  /// layouts, indices, non-finite scales); parse() and the Detector call it.
  void check() const;
  /// The model built into the program (src/vision/models/face_align.bin); throws
  /// ConfigError when it does not parse.
  static const AlignModel& builtin();

 private:
  /// parse(), but the tree leaves and the linear maps' weights (nineteen twentieths of the
  /// built-in model) are read in place when aligned, not copied: for the built-in model's
  /// static, read-only bytes only, which outlive the model and every copy of it.
  static AlignModel parse_static(std::span<const std::byte> bytes);
};

/// Per-call buffers (grow only).
/// Descriptor length a stage reads.
int stage_input_length(const AlignModel& m, std::size_t stage) noexcept;
/// Fills out (size >= stage_input_length) with what stage `stage` reads for `shape`; false
/// on a degenerate window.
struct AlignScratch;
bool stage_descriptor(const RgbView& img, const AlignModel& m, std::size_t stage,
                      const Shape68& shape, AlignScratch& s, std::span<float> out) noexcept;

struct AlignScratch {
  std::vector<float> grey, work, hist, desc, delta, feat;
  void reserve(const AlignModel& m);
};

/// The descriptor of `w` (out.size() >= spec.length()). Pixels outside the image repeat the
/// border. Returns false when the window is degenerate (side < 4 px, not finite).
bool window_descriptor(const RgbView& img, const Window& w, const HogSpec& spec, AlignScratch& s,
                       std::span<float> out) noexcept;

/// Runs the global stages of the cascade from `start`, then the trees (if any) from the window
/// of their shape, then (with `all`) the local stages; out = the 68 points (in the alignment's
/// frame). False on a degenerate window at any stage (then out is unspecified).
bool align(const RgbView& img, const AlignModel& m, const Window& start, AlignScratch& s,
           Shape68& out, bool all = false) noexcept;
/// The tree cascade from a start rectangle given in pixel-index coordinates (a pixel's centre
/// at its integer index, the convention of dlib's shape_predictor: x0, y0 its top-left, x1, y1
/// its bottom-right corner); out in the alignment's frame (centres at +0.5). False when
/// the model has no trees or the rectangle is degenerate.
bool ert_fit(const RgbView& img, const AlignModel& m, double x0, double y0, double x1, double y1,
             AlignScratch& s, Shape68& out) noexcept;
/// The tree cascade in place, started from the window of `shape` (its square in pixel-index
/// coordinates), as align() runs it after the global stages. True (shape unchanged) when the
/// model has no trees; false on a degenerate window.
bool ert_from_window(const RgbView& img, const AlignModel& m, AlignScratch& s,
                     Shape68& shape) noexcept;
/// The lip trees' square for a shape (AlignModel::lip_scale; side 0 when the corners meet).
Window lip_window(const AlignModel& m, const Shape68& shape) noexcept;
/// The lip trees (when the model has them) from lip_window(shape): points 48..67 of `shape`
/// replaced by theirs. True with the shape unchanged when the model has none; false (shape
/// unchanged) when the window is degenerate or a point comes out non-finite.
/// `from_points` (0..1) weighs `shape`'s own lips in the trees' first shape against their mean
/// shape (0: the mean, as dlib starts the trees, and as they are trained).
bool lip_fit(const RgbView& img, const AlignModel& m, AlignScratch& s, Shape68& shape,
             double from_points = 0.0) noexcept;
/// The grey value the trees read: (R + 2 G + B) / 4, truncated.
inline std::uint8_t ert_grey(std::uint8_t r, std::uint8_t g, std::uint8_t b) noexcept {
  return static_cast<std::uint8_t>((r + 2 * g + b) >> 2);
}
/// Runs `stages` stages from `shape` (training uses it stage by stage).
bool align_from(const RgbView& img, const AlignModel& m, std::size_t first_stage,
                std::size_t stage_count, AlignScratch& s, Shape68& shape) noexcept;
/// Mean shape placed in a window.
Shape68 place_mean_shape(const AlignModel& m, const Window& w) noexcept;

/// The global stages from `shape` for the scan: before stage k runs, its input is scored by
/// the model's gate k (when `gated` and the model has one). 1: all ran; 0: a gate turned the
/// window away; -1: a degenerate window.
int align_scan(const RgbView& img, const AlignModel& m, AlignScratch& s, Shape68& shape,
               bool gated) noexcept;

/// Stages 0 .. count - 1 from `shape` as align_from runs them, each stage's input copied into
/// `inputs` one after the other (its size at least the sum of their stage_input_length): what
/// the scan gates are trained on. False on a degenerate window or too short `inputs`.
bool align_recording(const RgbView& img, const AlignModel& m, std::size_t count, AlignScratch& s,
                     Shape68& shape, std::span<float> inputs) noexcept;

/// The detector's scan of the whole frame (DetectorConfig::align_search_*): square windows at
/// `sizes` sizes, the smallest min_side x width, each next 4/3 larger, centres step x the side
/// apart and centred on the frame (in the alignment's frame the image spans 0 .. width),
/// smallest size first, row by row. Each size gets an equal share of out.size(); a grid that
/// would not fit in its share is spread wider (its step grows), so the whole frame is still
/// covered. Returns how many windows it wrote.
int scan_windows(int width, int height, int sizes, double min_side, double step,
                 std::span<Window> out) noexcept;

/// Length of the face score's input, and the input itself for `shape` (false on a degenerate
/// window).
int face_input_length(const AlignModel& m) noexcept;
bool face_descriptor(const RgbView& img, const AlignModel& m, const Shape68& shape, AlignScratch& s,
                     std::span<float> out) noexcept;
/// Face score of the window of `shape` (NaN on a degenerate window).
double face_score(const RgbView& img, const AlignModel& m, const Shape68& shape,
                  AlignScratch& s) noexcept;
/// A tracked frame's step: the last global stage and the trees from the shape's own window;
/// returns the new shape's face score (NaN when a window degenerates; shape then unspecified).
double realign(const RgbView& img, const AlignModel& m, AlignScratch& s, Shape68& shape) noexcept;
/// Up to `passes` more times realign(), each pass kept only when the face score rises above `score`
/// (the shape's face score: updated). The trees end closer to the face when they start from a
/// window that already fits it. Returns the passes kept.
int refine_alignment(const RgbView& img, const AlignModel& m, int passes, AlignScratch& s,
                     Shape68& shape, double& score) noexcept;
/// The mouth window of a shape.
Window mouth_window(const AlignModel& m, const Shape68& shape) noexcept;
/// The shape part of the open score's input: the 20 lip points 48..67 in the mouth's own frame
/// (origin the mean of the 20, x along p48 -> p54, unit the corner distance), x then y per
/// point, then the inner-lip gap ratio of derive().
inline constexpr int kOpenShapeFeatures = 41;
/// Length of the open score's input, and the input itself (false on a degenerate window or
/// mouth).
int open_input_length(const AlignModel& m) noexcept;
bool open_descriptor(const RgbView& img, const AlignModel& m, const Shape68& shape, AlignScratch& s,
                     std::span<float> out) noexcept;
/// Open score of the mouth window (NaN on a degenerate window).
double open_score(const RgbView& img, const AlignModel& m, const Shape68& shape,
                  AlignScratch& s) noexcept;
/// Length of the opening regressor's input, and the input itself (false on a degenerate
/// window or mouth).
int opening_input_length(const AlignModel& m) noexcept;
bool opening_descriptor(const RgbView& img, const AlignModel& m, const Shape68& shape,
                        AlignScratch& s, std::span<float> out) noexcept;
/// The opening trees' anchors: the 20 lip points 48..67 (0..19), then the midpoints of the
/// three inner-lip pairs whose distances make the gap (20..22: 61-67, 62-66, 63-65).
inline constexpr int kOpeningAnchors = 23;
PointF opening_anchor(const Shape68& shape, int anchor) noexcept;
/// The grey values (ert_grey; 0 outside the image) of the opening trees' feature pixels for
/// `shape` into out (size >= pool); false when the mouth is degenerate (corners meet).
bool opening_tree_pixels(const RgbView& img, const ErtLevel& trees, const Shape68& shape,
                         std::span<float> out) noexcept;
/// The sum of the opening trees' leaves that `pixels` (opening_tree_pixels) reach (not capped:
/// mouth_opening() caps it at AlignModel::opening_tree_raise).
double opening_tree_sum(const ErtLevel& trees, std::span<const float> pixels) noexcept;

/// The open score and the opening estimate of one mouth.
struct MouthReading {
  double open_score = 0.0;  ///< NaN on a degenerate window
  /// Inner-lip gap / mouth width: the points' gap_ratio (derive()) plus the opening
  /// regressor's correction and the opening trees' (each when the model has it; the trees'
  /// at most AlignModel::opening_tree_raise), clamped to 0 .. 1; NaN on a degenerate window.
  double opening = 0.0;
};
MouthReading mouth_reading(const RgbView& img, const AlignModel& m, const Shape68& shape,
                           AlignScratch& s) noexcept;
/// mouth_reading()'s opening alone; without `trees` the opening trees' correction is left out
/// (what they are trained to correct). NaN on a degenerate window or mouth.
double mouth_opening(const RgbView& img, const AlignModel& m, const Shape68& shape, AlignScratch& s,
                     bool trees = true) noexcept;

/// Points derived from the 68 (data README): nostrils mean(31,32) and mean(34,35), nostril
/// midpoint mean(31..35), mouth centre mean(48..67), inner-lip gap / mouth width.
struct ShapePoints {
  PointF nostril_left, nostril_right, nostril_mid, mouth, eye_left, eye_right;
  double gap_ratio = 0.0;
};
ShapePoints derive(const Shape68& s) noexcept;

}  // namespace mealassist::vision
