// Scoring one method's output against one face's ground truth, and the aggregate numbers
// of the report (rates, IOD-normalised error fractions, open/closed confusion).
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "mealassist/eval/landmarks.hpp"
#include "mealassist/eval/methods.hpp"

namespace mealassist::eval {

/// A face's ground truth in the crop's pixels.
struct GroundTruth {
  cv::Rect2f face_box;               ///< landmark bounding box or the human box
  std::optional<FacePoints> points;  ///< from the 68 points (when the folder has them)
  std::optional<bool> open;          ///< mouth open
};

/// One method on one face.
struct Score {
  bool found = false;                     ///< face_matches(output face, ground-truth box)
  std::optional<double> nostril_err_iod;  ///< |nostril midpoint - truth| / IOD (when both exist)
  std::optional<double> mouth_err_iod;    ///< |mouth centre - truth| / IOD
  std::optional<bool> open_pred;          ///< methods with an open output; no face = closed
  /// The method's mouth-opening ratio on the annotated face (found, and the method gives one).
  std::optional<double> opening_pred;
};

/// A reported face box counts as the annotated face when its centre lies inside the truth box
/// grown by 10 % on each side and its width is 0.4 .. 2.5 times the truth box's width.
bool face_matches(const cv::Rect2f& found, const cv::Rect2f& truth);

Score score(const MethodOutput& out, const GroundTruth& truth, bool method_has_open);

/// Binary confusion counts, "open" is the positive class.
struct Confusion {
  int tp = 0, fp = 0, tn = 0, fn = 0;
  void add(bool predicted, bool truth);
  int total() const { return tp + fp + tn + fn; }
  double accuracy() const;   ///< (tp + tn) / total; NaN when empty
  double precision() const;  ///< tp / (tp + fp); NaN when nothing predicted open
  double recall() const;     ///< tp / (tp + fn); NaN when nothing is open
};

/// Share of `n_total` faces whose error is <= threshold (faces without an error count as
/// failures: they are in n_total but not in errors). NaN when n_total == 0.
double fraction_within(const std::vector<double>& errors, int n_total, double threshold);
/// Linear-interpolated quantile q in [0, 1] of the values; NaN when empty.
double quantile(std::vector<double> values, double q);

}  // namespace mealassist::eval
