// DetectorConfig presets and validation, Reason names.
#include <charconv>
#include <cmath>
#include <string>
#include <tuple>
#include <type_traits>
#include <variant>
#include <vector>

#include "mealassist/common/error.hpp"
#include "mealassist/vision/detector.hpp"

namespace mealassist::vision {

DetectorConfig DetectorConfig::thesis() {
  // The member initialisers ARE the thesis's numbers (3.8 - 3.22); where the thesis gives no
  // number (dark threshold t, profile window, h_nose estimate, open-area threshold, head drop),
  // they are our documented choices.
  return DetectorConfig{};
}

DetectorConfig DetectorConfig::defaults() {
  DetectorConfig c = thesis();
  // 1. |slope| < 0.7 instead of 0.5: 0.5 is only 26.6 deg of head roll, so a face tilted
  //    30 deg (SPEC's test case, and a person resting the head on a shoulder) loses its
  //    nostril pair. tan(35 deg) = 0.7. The score (3.15) still prefers level pairs.
  c.pair_slope_max = 0.7;
  // 2. Nostril area up to 0.8 % of the face rectangle and pair distance up to 35 % of the
  //    face width (besides the thesis's fixed 200 px / 50 px @640): the fixed limits hold for
  //    300 .. 1000 mm only; a face filling half the frame (250 mm) has 220 px nostrils.
  c.nostril_area_max_face_frac = 0.008;
  c.pair_distance_max_face_frac = 0.35;
  // 3. No absolute colour caps (R < 160, G < 120, B < 90 -> 256): only the rule's ratios and
  //    differences remain, which a uniform exposure change does not move. Tuned on 300 faces
  //    of helen_mouth_open_fantopop (`mealassist evaluate --limit 300`, spread evenly): found
  //    50.5 -> 73.0 %; measured on every folder by mealassist evaluate (docs/evaluation.md).
  c.skin.r_max = 256;
  c.skin.g_max = 256;
  c.skin.b_max = 256;
  // 4. Nostrils are pixels darker than 0.7 x the mean red of the square around them (half side
  //    4 % of the face width), searched in the band 20 .. 95 % of the face height, middle 80 %
  //    of its width, instead of R < 0.55 x the skin median over the whole face rectangle. On
  //    these photos the true nostrils are often only 10 % darker than the face: a contrast
  //    against their surroundings finds more of them. Same tuning
  //    set: nostril midpoint <= 0.10 IOD 10.7 -> 15.7 % (with 3.).
  c.nostril_local_ratio = 0.7;
  c.nostril_local_radius_face_frac = 0.04;
  // 5. The pair score (3.15) also grows with the distance of the pair's midpoint from where
  //    nostrils sit (the face rectangle's centre column, 55 % of its height): e x (1 + 20 x
  //    (distance / face width)^2). Without it the wide band's closest dark pair wins (eyes,
  //    brows, mouth corners). Same tuning set: nostrils <= 0.10 IOD 17.1 -> 19.6 %.
  c.pair_position_weight = 20.0;
  c.pair_expected_y_frac = 0.55;
  // 6. Learned alignment (align.hpp, trained by scripts/train.sh) instead of the dark-blob
  //    steps 5-8: the skin rectangle of step 4 starts 3 linear stages and 12 x 300
  //    regression trees to the 68 face points; a face score (window + eyes, nose, mouth)
  //    rejects skin-coloured non-faces; the open state is a mouth score. Held-out folds
  //    (scripts/evaluate_folds.sh, docs/evaluation.md), blob pipeline -> this (with
  //    12 x 150 trees): afw face found 79.5 -> 73.2 %, nostrils <= 0.10 IOD 4.8 -> 63.1 %,
  //    mouth <= 0.15 IOD 0.9 -> 66.7 %, false-face views 74 -> 1 / 0 (fold models); 300
  //    trees per level instead of 150 (afw fold 0): nostrils 79.9 -> 82.0 %, mouth
  //    82.7 -> 84.2 %. Items 1-5 still shape the skin stage and the blob pipeline
  //    (learned_alignment = false).
  c.learned_alignment = true;
  // 7. One skin component: more candidates (each aligned and scored, the best face score
  //    wins) found 0.7 points more faces on afw fold 0/2 at 2-3 x the time and more false
  //    faces (3 -> 5 views of 100).
  c.face_candidates = 1;
  // 8. Up to six more starts (the rectangle x 0.75, x 1.33, higher, lower, left, right) while
  //    none passes the face score: with the tree model, afw fold 0/2 found 71.2 -> 78.4 %,
  //    mouth-open set 72.9 -> 80.5 %, false-face views 0 -> 1 of 100; a frame without a face
  //    then costs up to 7 alignments (docs/detector.md: measured times).
  c.align_retry_starts = 6;
  // 9. Still none: a scan of the whole frame (2 window sizes, a quarter and a third of the
  //    frame width, centres 0.4 side apart: 72 windows at 640 x 480), each through the linear
  //    stages and face-scored, the 4 best on through the trees. With the fold models
  //    (evaluate --fold K/2, held out): afw found 78.4 -> 92.1 % (fold 0) and 69.5 -> 90.9 %
  //    (fold 1), mouth-open set 80.8 -> 99.8 and 82.9 -> 98.9 %; false-face views 1 -> 4 and
  //    0 -> 0 of 100; a frame without a face then costs about 14 ms (docs/detector.md: measured).
  c.align_search_scales = 2;
  // 10. Open when the measured opening (vision::mouth_opening: the points' inner-lip gap /
  //     mouth width, corrected by the model's opening regressor and trees) exceeds 0.18,
  //     instead of the open score. With the shipped recipe's fold models (docs/evaluation.md,
  //     afw and HELEN held out, summed), the opening alone against the truth's 0.15 cut: closed
  //     mouths called open 2.9 %, clearly closed ones 1.6 %; a cut of 0.15 is more accurate
  //     (88.0 % against 85.4 %) but calls 6.9 % of the closed mouths open. A higher cut calls
  //     fewer closed mouths open, and more open ones closed (0.19: clearly open mouths found
  //     74.8 -> 66.8 %, clearly closed ones called open 1.6 -> 1.0 %).
  c.align_open_gap = 0.18;
  // 10b. That answer reads the opening capped at the 68-point trees' own lips' ratio + 0.08.
  //     The same folds: closed mouths called open 2.9 -> 2.1 %, clearly closed ones 1.6 ->
  //     0.8 %, clearly open ones found 74.8 -> 72.8 %.
  c.align_open_cap = 0.08;
  // 11. One more pass of the last global stage and the trees from the found points' own
  //     window, kept when the face score rises. On the HELEN faces the shipped trees never saw
  //     (scripts/helen_unseen.sh, docs/detector.md): nostrils <= 0.10 IOD 93.5 -> 96.1 %,
  //     mouth <= 0.15 IOD 95.7 -> 96.6 %; it costs one stage, the trees and the face score
  //     more on a frame searched afresh (tracked frames do this anyway).
  c.align_refine_passes = 1;
  return c;
}

DetectorConfig DetectorConfig::preset(std::string_view name) {
  if (name == "thesis") return thesis();
  if (name == "default" || name == "defaults") return defaults();
  throw ConfigError("unknown detector preset '" + std::string(name) +
                    "' (expected 'thesis' or 'default')");
}

namespace {
void need(bool ok, const char* field, const std::string& why) {
  if (!ok) throw ConfigError(std::string("detector config: ") + field + " " + why);
}
bool finite_pos(double v) { return std::isfinite(v) && v > 0.0; }
}  // namespace

// long function: one flat list of checks, one a field; split, they would only be harder to find
void DetectorConfig::validate() const {
  const SkinRule& s = skin;
  need(s.r_max > 0 && s.r_max <= 256, "skin.r_max", "must be in 1..256");
  need(s.g_max > 0 && s.g_max <= 256, "skin.g_max", "must be in 1..256");
  need(s.b_max > 0 && s.b_max <= 256, "skin.b_max", "must be in 1..256");
  need(std::abs(s.rg_min) < 256 && std::abs(s.gb_min) < 256, "skin.rg_min/gb_min",
       "must be in -255..255");
  need(std::isfinite(s.rb_factor) && s.rb_factor >= 0.0 && s.rb_factor < 100.0, "skin.rb_factor",
       "must be in [0, 100)");
  for (auto [lo, hi, name] :
       {std::tuple{s.r_lo, s.r_hi, "skin.r_lo/r_hi"}, std::tuple{s.g_lo, s.g_hi, "skin.g_lo/g_hi"},
        std::tuple{s.b_lo, s.b_hi, "skin.b_lo/b_hi"}})
    need(std::isfinite(lo) && std::isfinite(hi) && lo >= 0.0 && hi <= 1.0 && lo < hi, name,
         "must satisfy 0 <= lo < hi <= 1");
  need(s.sum_min >= 0 && s.sum_min <= 765, "skin.sum_min", "must be in 0..765");
  need(std::isfinite(skin_sum_min_frac) && skin_sum_min_frac >= 0.0 && skin_sum_min_frac < 1.0,
       "skin_sum_min_frac", "must be in [0, 1)");
  need(!normalise_exposure || (finite_pos(normalise_target) && normalise_target < 255.0),
       "normalise_target", "must be in (0, 255)");
  need(block_px_at_640 >= 4 && block_px_at_640 <= 128, "block_px_at_640", "must be in 4..128");
  need(smooth_min_count >= 1 && smooth_min_count <= 9, "smooth_min_count", "must be in 1..9");
  need(min_face_blocks >= 1, "min_face_blocks", "must be >= 1");
  need(finite_pos(face_aspect_w) && finite_pos(face_aspect_h), "face_aspect_w/h",
       "must be positive");
  need(min_face_skin_px_at_640 >= 1, "min_face_skin_px_at_640", "must be >= 1");
  need(std::isfinite(profile_half_window_frac) && profile_half_window_frac >= 0.0 &&
           profile_half_window_frac < 1.0,
       "profile_half_window_frac", "must be in [0, 1)");
  need(finite_pos(nostril_dark_ratio) && nostril_dark_ratio <= 2.0, "nostril_dark_ratio",
       "must be in (0, 2]");
  need(nostril_t_min >= 0 && nostril_t_min <= nostril_t_max && nostril_t_max <= 256,
       "nostril_t_min/max", "must satisfy 0 <= min <= max <= 256");
  need(nostril_area_min_at_640 >= 1 && nostril_area_min_at_640 <= nostril_area_max_at_640,
       "nostril_area_min/max_at_640", "must satisfy 1 <= min <= max");
  need(finite_pos(nostril_aspect_min) && nostril_aspect_min < nostril_aspect_max &&
           std::isfinite(nostril_aspect_max),
       "nostril_aspect_min/max", "must satisfy 0 < min < max");
  need(finite_pos(pair_area_ratio_min) && pair_area_ratio_min < pair_area_ratio_max &&
           std::isfinite(pair_area_ratio_max),
       "pair_area_ratio_min/max", "must satisfy 0 < min < max");
  need(std::isfinite(nostril_area_max_face_frac) && nostril_area_max_face_frac >= 0.0 &&
           nostril_area_max_face_frac < 1.0,
       "nostril_area_max_face_frac", "must be in [0, 1)");
  need(std::isfinite(pair_distance_max_face_frac) && pair_distance_max_face_frac >= 0.0 &&
           pair_distance_max_face_frac <= 2.0,
       "pair_distance_max_face_frac", "must be in [0, 2]");
  need(finite_pos(pair_slope_max), "pair_slope_max", "must be positive");
  need(finite_pos(pair_distance_max_at_640), "pair_distance_max_at_640", "must be positive");
  need(std::isfinite(pair_slope_weight) && pair_slope_weight >= 0.0, "pair_slope_weight",
       "must be >= 0");
  need(finite_pos(mouth_w_over_h_nose), "mouth_w_over_h_nose", "must be positive");
  need(finite_pos(mouth_h_under_over_h_nose), "mouth_h_under_over_h_nose", "must be positive");
  need(finite_pos(h_nose_over_face_height) && h_nose_over_face_height <= 1.0,
       "h_nose_over_face_height", "must be in (0, 1]");
  need(std::isfinite(mouth_alpha_px_at_640) && mouth_alpha_px_at_640 >= 0.0,
       "mouth_alpha_px_at_640", "must be >= 0");
  need(std::isfinite(mouth_beta_px_at_640) && mouth_beta_px_at_640 >= 0.0, "mouth_beta_px_at_640",
       "must be >= 0");
  need(finite_pos(mouth_dark_ratio) && mouth_dark_ratio <= 2.0, "mouth_dark_ratio",
       "must be in (0, 2]");
  need(std::isfinite(mouth_open_area_frac) && mouth_open_area_frac >= 0.0 &&
           mouth_open_area_frac < 1.0,
       "mouth_open_area_frac", "must be in [0, 1)");
  need(face_candidates >= 1 && face_candidates <= kMaxFaceCandidates, "face_candidates",
       "must be in 1..8");
  need(std::isfinite(face_centre_weight) && face_centre_weight >= 0.0, "face_centre_weight",
       "must be >= 0");
  need(std::isfinite(pair_position_weight) && pair_position_weight >= 0.0, "pair_position_weight",
       "must be >= 0");
  need(std::isfinite(pair_expected_y_frac) && pair_expected_y_frac >= 0.0 &&
           pair_expected_y_frac <= 1.0,
       "pair_expected_y_frac", "must be in [0, 1]");
  need(std::isfinite(nostril_t_quantile) && nostril_t_quantile >= 0.0 && nostril_t_quantile < 1.0,
       "nostril_t_quantile", "must be in [0, 1)");
  need(std::isfinite(nostril_band_top) && std::isfinite(nostril_band_bottom) &&
           nostril_band_top >= 0.0 && nostril_band_top < nostril_band_bottom &&
           nostril_band_bottom <= 1.0,
       "nostril_band_top/bottom", "must satisfy 0 <= top < bottom <= 1");
  need(std::isfinite(nostril_band_width) && nostril_band_width > 0.0 && nostril_band_width <= 1.0,
       "nostril_band_width", "must be in (0, 1]");
  need(
      std::isfinite(nostril_local_ratio) && nostril_local_ratio >= 0.0 && nostril_local_ratio < 1.0,
      "nostril_local_ratio", "must be in [0, 1)");
  need(finite_pos(nostril_local_radius_face_frac) && nostril_local_radius_face_frac < 0.5,
       "nostril_local_radius_face_frac", "must be in (0, 0.5)");
  need(std::isfinite(mouth_t_quantile) && mouth_t_quantile >= 0.0 && mouth_t_quantile < 1.0,
       "mouth_t_quantile", "must be in [0, 1)");
  need(std::isfinite(mouth_open_aspect) && mouth_open_aspect >= 0.0, "mouth_open_aspect",
       "must be >= 0");
  need(std::isfinite(head_down_nostril_y_frac) && head_down_nostril_y_frac > 0.0,
       "head_down_nostril_y_frac", "must be positive");
  need(std::isfinite(align_face_margin) && std::isfinite(align_open_margin),
       "align_face/open_margin", "must be finite");
  need(std::isfinite(align_open_gap) && align_open_gap >= 0.0 && align_open_gap < 1.0,
       "align_open_gap", "must be in [0, 1)");
  need(std::isfinite(align_lip_start) && align_lip_start >= 0.0 && align_lip_start <= 1.0,
       "align_lip_start", "must be in 0..1");
  need(std::isfinite(align_open_cap) && align_open_cap >= 0.0 && align_open_cap <= 1.0,
       "align_open_cap", "must be in 0..1");
  need(align_retry_starts >= 0 && align_retry_starts <= 6, "align_retry_starts", "must be in 0..6");
  need(align_search_scales >= 0 && align_search_scales <= 6, "align_search_scales",
       "must be in 0..6");
  need(align_refine_passes >= 0 && align_refine_passes <= 4, "align_refine_passes",
       "must be in 0..4");
  need(track_scan_slices >= 1 && track_scan_slices <= 16, "track_scan_slices", "must be in 1..16");
  need(track_slice_after >= 0 && track_slice_after <= 100000, "track_slice_after",
       "must be in 0..100000");
  need(std::isfinite(track_keep_margin) && track_keep_margin <= 0.0 && track_keep_margin >= -1.0,
       "track_keep_margin", "must be in -1..0 (a looser bar than a fresh search's, or the same)");
  need(track_keep_frames >= 0 && track_keep_frames <= 300, "track_keep_frames",
       "must be in 0..300 (10 s at 30 fps)");
  need(std::isfinite(align_search_min_side) && align_search_min_side >= 0.05 &&
           align_search_min_side <= 1.0,
       "align_search_min_side", "must be in [0.05, 1]");
  need(std::isfinite(align_search_step) && align_search_step >= 0.1 && align_search_step <= 1.0,
       "align_search_step", "must be in [0.1, 1]");
  need(align_search_keep >= 1 && align_search_keep <= kMaxSearchKeep, "align_search_keep",
       "must be in 1.." + std::to_string(kMaxSearchKeep));
  need(align_open_rule >= 0 && align_open_rule <= 3, "align_open_rule", "must be 0, 1, 2 or 3");
  need(std::isfinite(head_down_h_nose_frac) && head_down_h_nose_frac >= 0.0,
       "head_down_h_nose_frac", "must be >= 0");
}

std::string_view to_string(Reason r) noexcept {
  switch (r) {
    case Reason::ok:
      return "ok";
    case Reason::no_skin:
      return "no_skin";
    case Reason::no_face:
      return "no_face";
    case Reason::no_nostril_pair:
      return "no_nostril_pair";
    case Reason::mouth_closed:
      return "mouth_closed";
    case Reason::head_down:
      return "head_down";
    case Reason::bad_input:
      return "bad_input";
  }
  return "unknown";
}

// ---- Setting a field by name (mealassist detect / evaluate --set NAME=VALUE) ----
namespace {

using Member =
    std::variant<int DetectorConfig::*, double DetectorConfig::*, bool DetectorConfig::*>;
using SkinMember = std::variant<int SkinRule::*, double SkinRule::*>;
struct Field {
  std::string_view name;
  Member member;
};
struct SkinField {
  std::string_view name;
  SkinMember member;
};

// Every scalar field of DetectorConfig, in declaration order (align_model is not text).
const Field kFields[] = {
    {"normalise_exposure", &DetectorConfig::normalise_exposure},
    {"normalise_target", &DetectorConfig::normalise_target},
    {"skin_sum_min_frac", &DetectorConfig::skin_sum_min_frac},
    {"block_px_at_640", &DetectorConfig::block_px_at_640},
    {"smooth_min_count", &DetectorConfig::smooth_min_count},
    {"min_face_blocks", &DetectorConfig::min_face_blocks},
    {"face_aspect_w", &DetectorConfig::face_aspect_w},
    {"face_aspect_h", &DetectorConfig::face_aspect_h},
    {"min_face_skin_px_at_640", &DetectorConfig::min_face_skin_px_at_640},
    {"profile_half_window_frac", &DetectorConfig::profile_half_window_frac},
    {"nostril_dark_ratio", &DetectorConfig::nostril_dark_ratio},
    {"nostril_t_min", &DetectorConfig::nostril_t_min},
    {"nostril_t_max", &DetectorConfig::nostril_t_max},
    {"nostril_area_min_at_640", &DetectorConfig::nostril_area_min_at_640},
    {"nostril_area_max_at_640", &DetectorConfig::nostril_area_max_at_640},
    {"nostril_area_max_face_frac", &DetectorConfig::nostril_area_max_face_frac},
    {"nostril_aspect_min", &DetectorConfig::nostril_aspect_min},
    {"nostril_aspect_max", &DetectorConfig::nostril_aspect_max},
    {"nostril_drop_border", &DetectorConfig::nostril_drop_border},
    {"pair_area_ratio_min", &DetectorConfig::pair_area_ratio_min},
    {"pair_area_ratio_max", &DetectorConfig::pair_area_ratio_max},
    {"pair_slope_max", &DetectorConfig::pair_slope_max},
    {"pair_distance_max_at_640", &DetectorConfig::pair_distance_max_at_640},
    {"pair_distance_max_face_frac", &DetectorConfig::pair_distance_max_face_frac},
    {"pair_slope_weight", &DetectorConfig::pair_slope_weight},
    {"mouth_w_over_h_nose", &DetectorConfig::mouth_w_over_h_nose},
    {"mouth_h_under_over_h_nose", &DetectorConfig::mouth_h_under_over_h_nose},
    {"h_nose_over_face_height", &DetectorConfig::h_nose_over_face_height},
    {"eye_search", &DetectorConfig::eye_search},
    {"mouth_alpha_px_at_640", &DetectorConfig::mouth_alpha_px_at_640},
    {"mouth_beta_px_at_640", &DetectorConfig::mouth_beta_px_at_640},
    {"mouth_dark_ratio", &DetectorConfig::mouth_dark_ratio},
    {"mouth_open_area_frac", &DetectorConfig::mouth_open_area_frac},
    {"face_candidates", &DetectorConfig::face_candidates},
    {"face_centre_weight", &DetectorConfig::face_centre_weight},
    {"face_requires_nostrils", &DetectorConfig::face_requires_nostrils},
    {"nostril_t_quantile", &DetectorConfig::nostril_t_quantile},
    {"nostril_band_top", &DetectorConfig::nostril_band_top},
    {"nostril_band_bottom", &DetectorConfig::nostril_band_bottom},
    {"nostril_band_width", &DetectorConfig::nostril_band_width},
    {"nostril_local_ratio", &DetectorConfig::nostril_local_ratio},
    {"nostril_local_radius_face_frac", &DetectorConfig::nostril_local_radius_face_frac},
    {"pair_position_weight", &DetectorConfig::pair_position_weight},
    {"pair_expected_y_frac", &DetectorConfig::pair_expected_y_frac},
    {"mouth_t_quantile", &DetectorConfig::mouth_t_quantile},
    {"mouth_open_aspect", &DetectorConfig::mouth_open_aspect},
    {"learned_alignment", &DetectorConfig::learned_alignment},
    {"align_face_margin", &DetectorConfig::align_face_margin},
    {"align_retry_starts", &DetectorConfig::align_retry_starts},
    {"align_search_scales", &DetectorConfig::align_search_scales},
    {"align_search_min_side", &DetectorConfig::align_search_min_side},
    {"align_search_step", &DetectorConfig::align_search_step},
    {"align_search_keep", &DetectorConfig::align_search_keep},
    {"align_search_gate", &DetectorConfig::align_search_gate},
    {"align_refine_passes", &DetectorConfig::align_refine_passes},
    {"align_open_margin", &DetectorConfig::align_open_margin},
    {"align_open_gap", &DetectorConfig::align_open_gap},
    {"align_lip_start", &DetectorConfig::align_lip_start},
    {"align_open_cap", &DetectorConfig::align_open_cap},
    {"align_open_rule", &DetectorConfig::align_open_rule},
    {"track_faces", &DetectorConfig::track_faces},
    {"track_scan_slices", &DetectorConfig::track_scan_slices},
    {"track_slice_after", &DetectorConfig::track_slice_after},
    {"track_keep_margin", &DetectorConfig::track_keep_margin},
    {"track_keep_frames", &DetectorConfig::track_keep_frames},
    {"head_down_nostril_y_frac", &DetectorConfig::head_down_nostril_y_frac},
    {"head_down_h_nose_frac", &DetectorConfig::head_down_h_nose_frac}};
const SkinField kSkinFields[] = {
    {"skin.r_max", &SkinRule::r_max},         {"skin.g_max", &SkinRule::g_max},
    {"skin.b_max", &SkinRule::b_max},         {"skin.rg_min", &SkinRule::rg_min},
    {"skin.rb_factor", &SkinRule::rb_factor}, {"skin.gb_min", &SkinRule::gb_min},
    {"skin.r_lo", &SkinRule::r_lo},           {"skin.r_hi", &SkinRule::r_hi},
    {"skin.g_lo", &SkinRule::g_lo},           {"skin.g_hi", &SkinRule::g_hi},
    {"skin.b_lo", &SkinRule::b_lo},           {"skin.b_hi", &SkinRule::b_hi},
    {"skin.sum_min", &SkinRule::sum_min}};

bool parse_value(std::string_view v, bool& out) {
  if (v == "1" || v == "true" || v == "on") return out = true, true;
  if (v == "0" || v == "false" || v == "off") return out = false, true;
  return false;
}
// Numbers: std::from_chars's decimal form, with one leading '+' allowed too.
std::string_view unplus(std::string_view v) {
  return v.size() > 1 && v[0] == '+' && v[1] != '-' ? v.substr(1) : v;
}
bool parse_value(std::string_view v, int& out) {
  v = unplus(v);
  const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), out);
  return ec == std::errc() && end == v.data() + v.size() && !v.empty();
}
bool parse_value(std::string_view v, double& out) {
  v = unplus(v);
  double d = 0.0;
  const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), d);
  if (ec != std::errc() || end != v.data() + v.size() || v.empty() || !std::isfinite(d))
    return false;
  out = d;
  return true;
}

template <class Object, class Variant>
void set_member(Object& obj, const Variant& member, std::string_view name, std::string_view value) {
  std::visit(
      [&](auto ptr) {
        auto& field = obj.*ptr;
        auto parsed = field;
        if (!parse_value(value, parsed)) {
          using T = std::remove_reference_t<decltype(field)>;
          const char* kind = std::is_same_v<T, bool>  ? "true / false, on / off or 1 / 0"
                             : std::is_same_v<T, int> ? "a whole number"
                                                      : "a finite number";
          throw ConfigError("detector setting " + std::string(name) + ": '" + std::string(value) +
                            "' is not " + kind);
        }
        field = parsed;
      },
      member);
}

}  // namespace

void set_config_field(DetectorConfig& c, std::string_view name, std::string_view value) {
  for (const Field& f : kFields)
    if (f.name == name) return set_member(c, f.member, name, value);
  for (const SkinField& f : kSkinFields)
    if (f.name == name) return set_member(c.skin, f.member, name, value);
  throw ConfigError(
      "unknown detector setting '" + std::string(name) +
      "' (the fields of mealassist::vision::DetectorConfig, e.g. align_face_margin or skin.r_max)");
}

std::vector<std::string_view> config_field_names() {
  std::vector<std::string_view> v;
  for (const Field& f : kFields) v.push_back(f.name);
  for (const SkinField& f : kSkinFields) v.push_back(f.name);
  return v;
}

}  // namespace mealassist::vision
