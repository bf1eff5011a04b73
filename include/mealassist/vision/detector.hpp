// The thesis's face / nostril / mouth detector (SPEC section 4, thesis chapter 3), pure and
// allocation-free per frame once warm.
//
//   mealassist::vision::Detector det(mealassist::vision::DetectorConfig::defaults());
//   const auto& r = det.detect(view);          // view: RgbView over the camera frame
//   if (r.reason == Reason::ok) use(r.mouth_centre);   // mouth found and open
//
// Every threshold lives in DetectorConfig. Lengths and areas marked "@640" are given for a
// 640-pixel-wide image and scale with the image width: lengths by s = width / 640, areas by
// s * s. The mosaic block is round(block_px_at_640 * s) pixels (16 at 640), at least 4.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "mealassist/vision/geometry.hpp"
#include "mealassist/vision/image_view.hpp"

namespace mealassist::vision {

struct AlignModel;

/// The thesis's skin-colour rule (3.8): a pixel is skin when ALL hold (strict inequalities):
/// R < r_max, G < g_max, B < b_max, R - G > rg_min, R - rb_factor * B > 0, G - B > gb_min,
/// r_lo < R/(R+G+B) < r_hi, g_lo < G/(R+G+B) < g_hi, b_lo < B/(R+G+B) < b_hi, and (not in
/// the thesis, off by default) R + G + B >= sum_min.
/// The chromaticity and rb_factor thresholds are applied exactly at 1/10000 resolution.
struct SkinRule {
  int r_max = 160;
  int g_max = 120;
  int b_max = 90;
  int rg_min = 0;
  double rb_factor = 1.5;
  int gb_min = 0;
  double r_lo = 0.38, r_hi = 0.60;
  double g_lo = 0.27, g_hi = 0.49;
  double b_lo = 0.02, b_hi = 0.30;
  /// R + G + B >= sum_min (not in the thesis; 0 = no condition). Set per frame from
  /// DetectorConfig::skin_sum_min_frac when that is > 0.
  int sum_min = 0;
};

/// Every threshold of the detector. Use a preset: thesis() or defaults().
struct DetectorConfig {
  // -- colour normalisation (not in the thesis) --
  /// Before every colour test, darken the frame by one uniform gain so that the 95th
  /// percentile of R over the mosaic sample points is at most normalise_target (it never
  /// brightens: the rule's ratios and differences are gain-invariant, only its upper limits
  /// R < 160, G < 120, B < 90 are not). Off in the thesis preset.
  bool normalise_exposure = false;
  double normalise_target = 150.0;

  /// When > 0, skin also needs R + G + B >= this x the 95th percentile of R + G + B over the
  /// mosaic sample points of the frame: a brightness floor relative to the frame's exposure
  /// (rejects dark brown wood, hair and shadows whose chromaticity passes the rule).
  double skin_sum_min_frac = 0.0;

  // -- face (3.8 - 3.10, Fig. 3.14) --
  SkinRule skin;
  int block_px_at_640 = 16;    ///< mosaic block side @640 (thesis: 16 -> 40 x 30 blocks)
  int smooth_min_count = 1;    ///< keep a block when its 3x3 skin count g' >= this (3.10)
  int min_face_blocks = 4;     ///< largest component smaller than this -> no_face (not in thesis)
  double face_aspect_w = 3.0;  ///< face rectangle width : height = 3 : 4, k = sqrt(S / 12)
  double face_aspect_h = 4.0;
  int min_face_skin_px_at_640 = 400;  ///< second pass: fewer skin pixels -> no_face (not in thesis)

  // -- row profile (3.11, 3.12) --
  /// w'[y] averages w over rows y-n .. y+n with n = max(1, round(face height * this)).
  /// The thesis's "n = 80: the face divided into 80 rows" is read as n = height / 80.
  double profile_half_window_frac = 1.0 / 80.0;

  // -- nostrils (3.1, 3.6.1, 3.6.2, 3.15) --
  /// R < t is dark; t = nostril_dark_ratio * (median R of the skin pixels of the face),
  /// clamped to [nostril_t_min, nostril_t_max]. (The thesis does not give t.)
  double nostril_dark_ratio = 0.55;
  int nostril_t_min = 10;
  int nostril_t_max = 140;
  int nostril_area_min_at_640 = 10;  ///< px, inclusive (thesis: about 10 .. 200)
  int nostril_area_max_at_640 = 200;
  /// Upper area limit also allowed up to this fraction of the final face rectangle's area, so
  /// a face closer than the thesis's 300 mm keeps its nostrils (0 = off, the thesis).
  double nostril_area_max_face_frac = 0.0;
  double nostril_aspect_min = 1.0 / 3.0;  ///< exclusive, AR = (xR - xL) / (yB - yT) (3.7)
  double nostril_aspect_max = 3.0;
  bool nostril_drop_border = true;         ///< drop components touching the face rectangle
  double pair_area_ratio_min = 1.0 / 3.0;  ///< exclusive, S1 / S2
  double pair_area_ratio_max = 3.0;
  double pair_slope_max = 0.5;             ///< |dy/dx| < this (3.13)
  double pair_distance_max_at_640 = 50.0;  ///< centroid distance d < this, px (3.14)
  /// d may also reach this fraction of the final face width (0 = off, the thesis).
  double pair_distance_max_face_frac = 0.0;
  double pair_slope_weight = 10.0;  ///< e = (weight * |slope| + d) (1 - w'[ym]) (1 - w'[yn])

  // -- mouth (3.16 - 3.22) --
  double mouth_w_over_h_nose = 2.01;        ///< W / h_nose (3.20)
  double mouth_h_under_over_h_nose = 1.35;  ///< h_under / h_nose (3.20)
  /// h_nose (eyes to nostrils) estimated as this * final face height when the eyes are not used
  /// or not found (not in the thesis; 0.25 fits the synthetic face and average anthropometry).
  double h_nose_over_face_height = 0.25;
  /// Look for two dark eye blobs in a band above the nostrils and measure h_nose from them
  /// (falls back to the estimate when not found). Off in both presets (no measured gain yet).
  bool eye_search = false;
  double mouth_alpha_px_at_640 = 5.0;  ///< search starts alpha below the nostril centre
  double mouth_beta_px_at_640 = 5.0;   ///< and is beta narrower at each side (3.22)
  double mouth_dark_ratio = 0.55;      ///< mouth pixels: R < mouth_dark_ratio * skin median R
  /// Open when mouth area / (final face width * height) exceeds this (not in the thesis).
  double mouth_open_area_frac = 0.008;

  // -- robustness extensions (not in the thesis; all off in thesis()) --
  /// Up to this many mosaic components, largest first, are tried as the face; the first in
  /// which a nostril pair is found wins (1 = the thesis: the largest component only).
  int face_candidates = 1;
  /// When > 0 (and face_candidates > 1), the candidates are ranked by area / (1 + this x
  /// (distance of their centroid from the frame centre / half the frame width)^2) instead of
  /// area alone: the person sits in front of the camera (0 = off, the thesis).
  double face_centre_weight = 0.0;
  /// Report a face only when a nostril pair is found in it: skin-coloured regions without one
  /// (wood, fruit, walls) end in no_face (false = the thesis: any large skin region is a face).
  bool face_requires_nostrils = false;
  /// When > 0, the nostril threshold t is 1 + this quantile (0..1) of R over the nostril band
  /// (below), clamped to [nostril_t_min, nostril_t_max], and dark components are searched in
  /// the band only (instead of nostril_dark_ratio x skin median over the whole face rectangle).
  double nostril_t_quantile = 0.0;
  /// The nostril band as fractions of the final face rectangle: rows top .. bottom of its
  /// height, the middle `width` of its width (used when nostril_t_quantile or
  /// nostril_local_ratio is > 0).
  double nostril_band_top = 0.2;
  double nostril_band_bottom = 0.95;
  double nostril_band_width = 0.8;
  /// When > 0, a band pixel is dark when R < this x the mean R of the square around it
  /// (half side nostril_local_radius_face_frac x face width): darkness relative to the
  /// surrounding skin, insensitive to exposure and shading (takes precedence over the quantile).
  double nostril_local_ratio = 0.0;
  double nostril_local_radius_face_frac = 0.06;
  /// When > 0, the pair score e (3.15) is multiplied by 1 + this x (distance of the pair's
  /// midpoint from the expected nostril point / face width)^2; the expected point is the face
  /// rectangle's centre column at pair_expected_y_frac of its height (0 = off, the thesis).
  double pair_position_weight = 0.0;
  double pair_expected_y_frac = 0.6;
  /// When > 0, the mouth threshold is 1 + this quantile of R over the mouth search rectangle's
  /// samples (instead of mouth_dark_ratio x skin median), clamped like t.
  double mouth_t_quantile = 0.0;
  /// When > 0, the mouth is open when its dark component's height / width (in the rotated
  /// search grid) exceeds this, instead of the normalised-area rule (the ground truth's
  /// definition: inner-lip gap / mouth width).
  double mouth_open_aspect = 0.0;

  // -- learned alignment (not in the thesis; on in defaults()) --
  /// Steps 5-8 by the learned alignment of align.hpp instead of dark blobs: every mosaic
  /// candidate's coarse rectangle (step 4) starts the regression cascade to the 68 face points;
  /// the candidate with the best face score wins when that score exceeds the model's threshold
  /// + align_face_margin (else no_face); nostrils, mouth and eyes are the points' derivations
  /// (data README), open when the mouth score exceeds the model's open threshold +
  /// align_open_margin. Head down (step 9) from the eyes-to-nostrils distance.
  bool learned_alignment = false;
  /// The alignment model; null = the one built into the program (AlignModel::builtin()).
  std::shared_ptr<const AlignModel> align_model;
  double align_face_margin = 0.0;
  /// When no candidate passes the face score, up to this many more starts around the best
  /// one's rectangle (x 0.75, x 1.33, 0.15 side up / down / left / right), stopping at the
  /// first that passes (0 = none; costs time only on frames whose first start fails: up to
  /// 7 alignments on a frame without a face).
  int align_retry_starts = 0;
  /// When still none passes (or the frame has no skin at all): a scan of square windows over
  /// the whole frame at this many sizes (0 = off): the smallest align_search_min_side x the
  /// frame width, each next 4/3 larger, centres align_search_step x the side apart (each size
  /// gets an equal share of kMaxSearchWindows; a grid too fine for it is spread wider, so the
  /// whole frame is still covered). Every window goes through the linear stages and is face-scored;
  /// the align_search_keep best then get the trees and are scored again, best first, until one
  /// passes. Costs time only on frames the starts above missed (docs/detector.md: measured).
  int align_search_scales = 0;
  double align_search_min_side = 0.25;
  double align_search_step = 0.4;
  int align_search_keep = 4;
  /// The scan aligns only the windows that pass the model's scan gates (AlignModel::scan_gate,
  /// when the model has them): a window turned away at gate k costs k + 1 descriptors instead
  /// of the linear stages and the face score. Off in both presets: with the fold models' two
  /// gates (evaluate --fold K/2) face-free photos took 8-13 ms instead of 16-20 ms, but afw
  /// found fell 92.1 -> 91.4 % (fold 0) and 90.9 -> 88.3 % (fold 1): the hard faces are the
  /// ones the scan is for. A power-saving choice, for long stretches with nobody seated.
  bool align_search_gate = false;
  /// A found face's points go this many more times through the last global stage and the
  /// trees, from their own window (as a tracked frame's do), while the face score rises: the
  /// trees end closer to the face when they start from a window that already fits it
  /// (docs/detector.md: measured). 0 = off.
  int align_refine_passes = 0;
  double align_open_margin = 0.0;
  /// When > 0, the mouth is open when the measured opening (DetectionResult::opening:
  /// vision::mouth_opening) exceeds this,
  /// instead of the mouth score: the ground truth's own rule (0.15). Higher: fewer false
  /// "open" answers, at the cost of more open mouths called closed (docs/evaluation.md).
  double align_open_gap = 0.0;
  /// The lip trees' first shape (models with lip trees): 1 = the 68-point trees' lips, placed
  /// in the lip window; 0 = the lip trees' own mean shape (as dlib starts them); between, a
  /// blend of the two. From the 68-point trees' lips, an open mouth stays open more often
  /// (docs/evaluation.md: measured).
  double align_lip_start = 0.0;
  /// With lip trees, the open / closed answer (align_open_gap) reads the measured opening
  /// capped at the 68-point trees' own lips' inner-lip gap / mouth width plus this: where the
  /// lip trees, started in a wrong window, open lips that the face's points see closed, the
  /// answer follows the points. DetectionResult::opening itself is not capped. 1 = no cap.
  /// Measured in docs/evaluation.md.
  double align_open_cap = 1.0;
  /// How the open state is decided with the learned alignment: 0 the mouth score; 1 the
  /// thesis's rule (step 8: the largest dark component inside the points' mouth, R <
  /// mouth_dark_ratio x skin median, area / skin face rectangle > mouth_open_area_frac);
  /// 2 both must say open; 3 either.
  int align_open_rule = 0;

  // -- frame to frame (not in the thesis; used when detect() is given a FaceTrack) --
  /// With a track whose previous frame had a face, the trees start from the window of that
  /// frame's points (when that fails the face score, the whole cascade once more from that
  /// window); when the face score passes, the mosaic, the candidates and the scan are skipped
  /// (a tracked frame). Off: every frame is searched afresh.
  bool track_faces = true;
  /// Once more than track_slice_after frames in a row had no face (nobody seated: a face
  /// hidden for a moment, by the spoon say, still gets the whole search), each frame scans only
  /// every track_scan_slices-th window of the frame scan (align_search_*) and tries only every
  /// track_scan_slices-th retry start, the next slice on the next frame: all of them are tried
  /// every track_scan_slices frames (1 = all on every frame); a slice sends its share of the
  /// align_search_keep best windows on through the trees (at least one). The mosaic candidates
  /// still run on every frame.
  int track_scan_slices = 8;
  int track_slice_after = 15;
  /// A tracked face is kept while its face score passes the find bar (the model's threshold +
  /// align_face_margin) + track_keep_margin, a looser bar: a spoon across the mouth or a hand
  /// on the chin lowers the score of a face that is still there. At most track_keep_frames
  /// frames in a row under the find bar (0: never), then the frame is searched afresh.
  double track_keep_margin = -0.2;
  int track_keep_frames = 30;

  // -- head drop (3.9, Fig. 3.32 d) --
  /// Head down when the nostril centre lies lower than this fraction of the final face height
  /// (measured from its top), or when the eyes are found closer than head_down_h_nose_frac *
  /// face height above the nostrils. (The thesis gives no numbers.)
  double head_down_nostril_y_frac = 0.78;
  double head_down_h_nose_frac = 0.12;

  /// The thesis's numbers exactly (16 px blocks, g' >= 1, area 10..200, |slope| < 0.5, d < 50,
  /// W/h_nose 2.01, h_under/h_nose 1.35, alpha = beta = 5), our choices where it gives none.
  static DetectorConfig thesis();
  /// The recommended preset; each difference from thesis() is commented in detector.cpp and
  /// listed in docs/detector.md.
  static DetectorConfig defaults();
  /// "thesis" or "default"; throws mealassist::ConfigError naming the preset otherwise.
  static DetectorConfig preset(std::string_view name);
  /// Throws mealassist::ConfigError naming the first field out of range.
  void validate() const;
};

/// Sets one scalar field of `c` by its C++ name ("align_face_margin", "skin.r_max") from text
/// ("-0.1", "+4", "true" / "false", "on" / "off", "1" / "0"). Throws mealassist::ConfigError naming
/// the field for an unknown name or a value that does not parse as the field's type; ranges are
/// validate()'s job, so call it after the last field is set.
void set_config_field(DetectorConfig& c, std::string_view name, std::string_view value);
/// The names set_config_field knows, in declaration order (skin fields last, as "skin.NAME").
std::vector<std::string_view> config_field_names();

/// Why a frame has no (open) mouth; `ok` means an open mouth was found.
enum class Reason : std::uint8_t {
  ok,               ///< face, nostrils and an open mouth found
  no_skin,          ///< no mosaic block passes the skin rule
  no_face,          ///< skin, but no component / second pass large enough for a face
  no_nostril_pair,  ///< face found, no candidate pair passes the pair filters
  mouth_closed,     ///< face and nostrils found, mouth closed (or no dark mouth component)
  head_down,        ///< head hangs down: the mouth is not reported (choking risk)
  bad_input,        ///< null / empty view, bad stride, or smaller than 3 x 3 mosaic blocks
};
/// "ok", "no_skin", "no_face", "no_nostril_pair", "mouth_closed", "head_down", "bad_input".
std::string_view to_string(Reason r) noexcept;

/// One dark connected component kept as a nostril candidate (after the border, area and
/// aspect filters), in image pixels.
struct NostrilCandidate {
  PointF centroid;
  RectI box;
  int area_px = 0;
  double aspect = 0.0;  ///< (xR - xL) / (yB - yT), 3.7 (with +1 on both sides: whole pixels)
};

inline constexpr int kMaxNostrilCandidates = 64;
/// Most mosaic components DetectorConfig::face_candidates may ask for.
inline constexpr int kMaxFaceCandidates = 8;
/// At most this many windows in one frame's scan (align_search_scales); more are not tried.
inline constexpr int kMaxSearchWindows = 256;
/// Upper bound of align_search_keep.
inline constexpr int kMaxSearchKeep = 16;

/// Everything the detector found in one frame; fields past the failing step keep their
/// zero values (found flags false). Image pixels, image frame: pixel (x, y) has its centre at
/// (x, y), as in OpenCV (geometry.hpp), whichever step found a point (the thesis's dark-blob
/// centroids and the learned alignment's 68 points and what is derived from them alike).
struct DetectionResult {
  Reason reason = Reason::bad_input;

  // mosaic
  int block_px = 0;   ///< block side used for this image size
  int grid_cols = 0;  ///< blocks across (40 at 640 x 480)
  int grid_rows = 0;
  int skin_blocks = 0;  ///< blocks passing the skin rule before smoothing
  int face_blocks = 0;  ///< blocks of the largest smoothed component

  // face
  bool face_found = false;
  RectI coarse_face;  ///< 3k x 4k rectangle from the mosaic component (thesis's red frame)
  PointF coarse_centroid;
  RectI face;  ///< final rectangle from the per-pixel second pass (white frame)
  PointF face_centroid;
  int face_skin_px = 0;   ///< skin pixels of the second pass (inside coarse_face)
  int skin_median_r = 0;  ///< median R of those skin pixels

  // nostrils
  int dark_threshold = 0;  ///< t of R < t (3.1)
  std::array<NostrilCandidate, kMaxNostrilCandidates> candidates{};
  int candidate_count = 0;     ///< valid entries of candidates
  int candidates_dropped = 0;  ///< candidates beyond the capacity (ignored)
  bool nostrils_found = false;
  int pair_first = -1;      ///< index in candidates of the image-left nostril
  int pair_second = -1;     ///< index of the image-right nostril
  double pair_score = 0.0;  ///< e of (3.15), lower is better
  double pair_slope = 0.0;  ///< dy / dx
  double pair_distance_px = 0.0;
  PointF nostril_left;  ///< image-left nostril centroid (the person's right)
  PointF nostril_right;
  PointF nostril_centre;  ///< midpoint: the thesis's measurement point

  // eyes (only with eye_search)
  bool eyes_found = false;
  PointF eye_left, eye_right;
  double h_nose_px = 0.0;  ///< eyes-to-nostrils distance used for the mouth rectangle
  bool h_nose_from_eyes = false;

  // mouth
  bool mouth_searched = false;
  RotatedRectF mouth_search;  ///< C1 C2 C4 C3 of (3.22), turned with the nostril axis
  bool mouth_found = false;   ///< a dark component exists in the search rectangle
  RectI mouth_box;            ///< its bounding box (image pixels)
  PointF mouth_centre;        ///< its centroid
  int mouth_area_px = 0;
  double mouth_area_norm = 0.0;  ///< mouth_area_px / face.area()
  bool mouth_open = false;
  bool head_down = false;

  // learned alignment (only with DetectorConfig::learned_alignment)
  bool shape_found = false;  ///< the 68 points below are the face's
  std::array<PointF, 68> shape{};
  /// The same points with the mouth's as the 68-point trees placed it, before the lip trees
  /// (AlignModel::lips) placed it again: what a FaceTrack follows, so the lips do not move
  /// the next frame's window (equal to shape when the model has no lip trees).
  std::array<PointF, 68> track_shape{};
  double face_score = 0.0;  ///< best candidate's face score (NaN: no candidate could be scored)
  double open_score = 0.0;  ///< its mouth's open score
  /// Its mouth's opening, inner-lip gap / mouth width (0 closed, about 0.6 wide open): the
  /// points' gap ratio corrected by the model's opening regressor and opening trees, when it
  /// has them (vision::mouth_opening). NaN when no mouth was read (no points, the mouth
  /// outside the frame, head down).
  double opening = std::numeric_limits<double>::quiet_NaN();
  /// The scan of the whole frame (align_search_*), when it ran: its windows, and how many of
  /// them the model's scan gate turned away before any alignment.
  int search_windows = 0;
  int search_gated = 0;
  /// The face came from the previous frame's points (FaceTrack), without a search.
  bool tracked = false;
  /// ... and was kept on the looser tracking bar (DetectorConfig::track_keep_margin): its face
  /// score is under the bar a fresh search needs.
  bool kept_weak = false;
  /// The scan covered slice scan_slice of scan_slices (0 of 1: the whole frame).
  int scan_slice = 0;
  int scan_slices = 1;
};

/// What one camera's previous frame hands to the next (a value the caller keeps):
///   FaceTrack t;  for each frame { det.detect(view, t, r); t = next_track(r, t); }
struct FaceTrack {
  bool has_face = false;           ///< the previous frame had a face, with these points
  std::array<PointF, 68> shape{};  ///< its DetectionResult::track_shape (image frame)
  int frames_without_face = 0;     ///< consecutive frames without one (picks the scan slice)
  int weak_frames = 0;             ///< consecutive frames kept on the looser bar (kept_weak)
};
/// The track after a frame with result `r`: its points when it found a face (shape_found),
/// else none and one more frame without a face.
FaceTrack next_track(const DetectionResult& r, const FaceTrack& previous) noexcept;

/// The detector: owns its scratch buffers, so detect() allocates nothing once it has seen a
/// frame of the current size (or after reserve()). Not thread-safe; one per camera.
class Detector {
 public:
  /// Validates the config (throws mealassist::ConfigError).
  explicit Detector(const DetectorConfig& config = DetectorConfig::defaults());
  ~Detector();
  Detector(Detector&&) noexcept;
  Detector& operator=(Detector&&) noexcept;
  Detector(const Detector&) = delete;
  Detector& operator=(const Detector&) = delete;

  /// Factory spelling of the constructor.
  static std::unique_ptr<Detector> create(const DetectorConfig& config);

  /// Detects in one frame; the reference stays valid until the next call.
  const DetectionResult& detect(const RgbView& image);
  /// Same, writing into a caller-owned result.
  void detect(const RgbView& image, DetectionResult& out);
  /// Detects in one frame of a stream: the previous frame's face (track) is tried first and
  /// an empty stream is scanned a slice per frame (DetectorConfig::track_*). Without a face in
  /// the track and with track_scan_slices = 1 it is detect(image, out).
  void detect(const RgbView& image, const FaceTrack& track, DetectionResult& out);

  /// Sizes the scratch buffers for frames up to width x height (optional).
  void reserve(int width, int height);

  const DetectorConfig& config() const noexcept;
  /// The smoothed row profile w' of the last frame, one value per row of result.face.
  std::span<const float> row_profile() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mealassist::vision
