// From two per-image detections to the controller's Observation: the left/right consistency
// check (the two views' points must agree with the epipolar geometry and a plausible depth),
// triangulation of the mouth (and of the eyes and nostrils, for the head's pitch), and a
// temporal filter of the 3D mouth point and of the mouth-opening signal. Pure (time is a
// parameter); the detector's points go to the stereo model as they are (OpenCV's pixel
// convention at both ends, no half-pixel shifts).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string_view>
#include <utility>

#include "mealassist/control/controller.hpp"
#include "mealassist/stereo/model.hpp"
#include "mealassist/vision/detector.hpp"

namespace mealassist::control {

/// A round-ended band in an image (px): the projection of an arm link or the spoon, whose
/// pixels the patch match leaves out (the spoon in front of the mouth is not the mouth).
struct PixelCapsule {
  vision::PointF a, b;
  double radius_px = 0.0;
  bool contains(double x, double y) const;
};
inline constexpr int kMaxMaskCapsules = 6;

/// What one image gave (taken from a vision::DetectionResult).
struct ViewFeatures {
  bool face = false;
  bool head_down = false;       ///< the detector's own head-drop rule
  vision::PointF mouth;         ///< mouth centre
  vision::PointF eyes;          ///< midpoint of the outer eye corners (when face)
  vision::PointF nostrils;      ///< nostril midpoint
  double opening = 0.0;         ///< inner-lip gap / mouth width (NaN when the points give none)
  double mouth_width_px = 0.0;  ///< mouth corner distance (0 when unknown)
  /// The inner lips' midpoints (68-point markup 62 and 66), when the detector gave points.
  bool lips = false;
  vision::PointF lip_upper, lip_lower;
  /// The image the features came from (not owned; must outlive update()). With both views'
  /// images the observer refines the right view's mouth by matching the left view's mouth
  /// patch along the epipolar line (zero-mean normalised cross-correlation, sub-pixel).
  const vision::RgbView* image = nullptr;
  /// Where the arm and the spoon are in this image (from the commanded pose): left out of the
  /// patch match.
  std::array<PixelCapsule, kMaxMaskCapsules> mask{};
  int mask_count = 0;
};
ViewFeatures features_of(const vision::DetectionResult& r);

/// The result of matching the left mouth patch in the right image.
struct PatchMatch {
  bool ok = false;
  vision::PointF right;         ///< where the left patch's centre lies in the right image
  double score = 0.0;           ///< ZNCC of the best position (-1..1)
  double valid_fraction = 0.0;  ///< of the patch's weight left unmasked there
};
/// The patch and the search of match_patch(), px.
struct PatchSearch {
  int half_w = 24, half_h = 12;              ///< patch half sizes (half_w <= 128)
  int search_x = 12, search_y = 8;           ///< search half ranges (<= 64)
  int step = 1;                              ///< sample every step-th pixel of the patch
  double sigma_x_px = 0.0;                   ///< > 0: Gaussian column weights of this sigma
  std::span<const PixelCapsule> mask_left;   ///< pixels left out of the template
  std::span<const PixelCapsule> mask_right;  ///< pixels left out of the search image
  double min_valid_fraction = 0.3;           ///< of the patch's weight that must remain unmasked
};
/// Searches the right image for the left image's patch centred on `left`, within the search
/// ranges around `guess`, by (weighted) zero-mean normalised cross-correlation of the grey
/// values; sub-pixel by a parabola through the best score and its neighbours. Not ok when
/// the best lies on the search border or the patch is flat. Pure, no allocation.
PatchMatch match_patch(const vision::RgbView& left_img, vision::PointF left,
                       const vision::RgbView& right_img, vision::PointF guess,
                       const PatchSearch& search);

/// Why a frame pair did or did not give a measurement.
enum class PairVerdict : std::uint8_t {
  ok,
  no_face_left,
  no_face_right,
  epipolar_mismatch,  ///< the two views' mouths are not on each other's epipolar line
  no_match,           ///< the left mouth's patch was not found near the right view's mouth
  mouth_occluded,     ///< the face is there (its nostrils agree) but the mouth could not be
                      ///< measured: the position holds
  unrefined,          ///< measured from the detectors' points alone (no patch match: e.g. the
                      ///< spoon covers the mouth); less precise in depth
  implausible_depth,  ///< triangulated outside [min_depth_mm, max_depth_mm]
  no_triangulation,   ///< the stereo model could not intersect the rays
  head_down,          ///< a view's detector or the 3D pitch says the head hangs down
};
std::string_view to_string(PairVerdict v);

/// Settings (config section [perception]).
struct ObserverConfig {
  double max_epipolar_px = 4.0;  ///< consistency: mouth rays' epipolar mismatch (0.5..50)
  double max_epipolar_unrefined_px = 10.0;  ///< the same for the detectors' points alone
  double min_depth_mm = 250.0;              ///< plausible mouth depth Z (50..5000)
  double max_depth_mm = 1200.0;
  double position_tau_s = 0.15;       ///< time constant of the 3D mouth filter (0..2; 0 = off)
  double opening_tau_s = 0.03;        ///< time constant of the opening filter (0..2; 0 = off)
  double jump_reset_mm = 60.0;        ///< a measured jump larger than this restarts the filter
  double head_down_pitch_deg = 30.0;  ///< eyes -> mouth tilted back by more than this (10..80)
  bool refine_match = true;           ///< refine the right mouth by patch matching (needs images)
  double min_match_score = 0.5;       ///< ZNCC a patch match needs (0..1)
  double match_sigma_frac = 0.3;      ///< column weights' sigma / mouth width (0 = uniform; 0..2)
  /// The mouth is followed through the nostrils (which the spoon never covers): its offset from
  /// them is learned on frames where the spoon is clear of the mouth, with this time constant.
  bool anchor_to_nostrils = true;
  /// The matched mouth's depth is decided by the lip corners, which lie behind the lips'
  /// centre on a curved face: this much is taken off its Z (mm, -30..30; calibrate by holding
  /// the spoon tip to the lips, docs/controller.md). 4 mm: the synthetic head's measured offset.
  double mouth_depth_offset_mm = 4.0;
  double offset_tau_s = 0.3;  ///< (0..5)
  void validate() const;
};

/// The result of one pair, with what went into it (for logs and the dashboard).
struct PairObservation {
  Observation obs;  ///< what the controller gets
  PairVerdict verdict = PairVerdict::no_face_left;
  CameraPointMm mouth_raw_mm;  ///< this pair's unfiltered mouth (verdict ok / head_down)
  double epipolar_px = 0.0;
  double match_score = 0.0;  ///< ZNCC of the refined match (0 when not refined)
  bool refined = false;      ///< the mouth came from a patch match
  double pitch_deg = 0.0;    ///< head pitch from the 3D eyes -> mouth vector (0 upright)
  double opening_raw = 0.0;
  /// The lips' gap in mm: the distance between the triangulated inner upper and inner lower
  /// lip midpoints (both views' points; NaN without them, or when either pair fails the
  /// epipolar check for unrefined points).
  double lip_gap_mm = std::numeric_limits<double>::quiet_NaN();
};

class Observer {
 public:
  explicit Observer(const ObserverConfig& config);
  PairObservation update(double t_s, const ViewFeatures& left, const ViewFeatures& right,
                         const stereo::StereoModel& model);
  void reset();

 private:
  struct Refined {
    using Pairs = std::array<std::pair<vision::PointF, vision::PointF>, 2>;  ///< (left, right)
    Pairs pairs{};
    int n = 0;
    double score = -1.0;
    double valid_fraction = 1.0;
  };
  Refined refine(const ViewFeatures& left, const ViewFeatures& right,
                 vision::PointF ViewFeatures::*point, double half_w_frac, double half_h_frac,
                 int directions = 2) const;
  // The mean of the triangulated pairs[0 .. n), each within `limit` of the epipolar geometry,
  // at a plausible depth; else none, and out.verdict says why (out.epipolar_px: the last pair's).
  std::optional<CameraPointMm> measure(const Refined::Pairs& pairs, int n, double limit,
                                       const stereo::StereoModel& model,
                                       PairObservation& out) const;
  // The nostrils in 3D: matched from one view into the other (anchor_to_nostrils), else the
  // detectors' own points (within the looser limit); none when neither agrees.
  std::optional<CameraPointMm> measure_nostrils(const ViewFeatures& left, const ViewFeatures& right,
                                                const stereo::StereoModel& model,
                                                PairObservation& out) const;
  struct MouthMeasurement {
    std::optional<CameraPointMm> mouth_mm;  ///< the mouth in 3D (rig frame), if measured
    bool clean = false;  ///< from a patch match with (almost) every pixel unmasked
  };
  // The mouth in 3D: each view's mouth matched into the other, else the detectors' points.
  MouthMeasurement measure_mouth(const ViewFeatures& left, const ViewFeatures& right,
                                 const stereo::StereoModel& model, PairObservation& out) const;
  void filter_position(double t_s, const CameraPointMm& p);
  void filter_offset(double t_s, const CameraPointMm& d);
  void filter_opening(double t_s, const ViewFeatures& left, const ViewFeatures& right,
                      PairObservation& out);
  ObserverConfig config_;
  bool have_position_ = false;
  bool have_opening_ = false;
  double last_t_s_ = 0.0;
  double last_opening_t_s_ = 0.0;
  CameraPointMm position_;
  bool have_offset_ = false;  // mouth - nostrils, learned on frames with a clean mouth
  double last_offset_t_s_ = 0.0;
  CameraPointMm offset_;
  double opening_ = 0.0;
};

}  // namespace mealassist::control
