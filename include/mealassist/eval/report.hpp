// The evaluation report: Markdown + HTML tables per dataset folder (every method side by
// side), cumulative error curves (PNG, drawn with OpenCV), a gallery of the worst failures of
// mealassist's detector drawn with the ground truth and the detections, one CSV per folder
// with every face's result, and the detector's accuracy targets checked.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "mealassist/eval/evaluate.hpp"

namespace mealassist::eval {

/// Aggregate of one method over a set of faces.
struct MethodSummary {
  int faces = 0;
  int found = 0;
  int with_points = 0;          ///< faces with 68-point truth (errors measurable)
  std::vector<double> nostril;  ///< errors / IOD of faces where the method gave nostrils
  std::vector<double> mouth;    ///< errors / IOD of faces where it gave a mouth centre
  Confusion open;               ///< every face with an open/closed truth (no face = closed)
  Confusion open_when_found;    ///< the same, only faces the method found
  std::vector<double> time_ms;
  std::map<std::string, int> reasons;
  /// Faces with 68-point truth, for methods that give an opening ratio: (the truth's ratio, the
  /// method's, NaN when it did not find the face or give one).
  std::vector<std::pair<double, double>> opening;
  /// Faces with 68-point truth and an open / closed answer from the method: (the truth's
  /// ratio, the method's answer; a face not found = closed).
  std::vector<std::pair<double, bool>> answers;

  double found_rate() const;
  double nostril_within(double t) const;  ///< share of with_points faces with error <= t
  double mouth_within(double t) const;
};
MethodSummary summarise(const std::vector<const FaceRecord*>& faces, size_t method);

/// The mouth-opening ratio (inner-lip gap / mouth width) against the truth's, and the open /
/// closed answer of the method's ratio cut at `cut` against the truth's cut at `truth_cut`
/// (a face not found = closed).
struct OpeningSummary {
  int faces = 0;            ///< faces with truth
  int measured = 0;         ///< of them, with a ratio from the method
  double median_err = 0.0;  ///< |ratio - truth|, over the measured faces
  double p90_err = 0.0;
  Confusion cut;  ///< ratio > cut against truth > truth_cut, every face
  int clear_closed = 0, clear_closed_called_open = 0;  ///< truth <= 0.10
  int clear_open = 0, clear_open_called_open = 0;      ///< truth >= 0.20
};
OpeningSummary summarise_opening(const MethodSummary& s, double cut = kMouthOpenRatio,
                                 double truth_cut = kMouthOpenRatio);
/// The method's own open / closed answers (MethodSummary::answers) against the truth's ratio
/// cut at `truth_cut`, with the clear cases: an OpeningSummary without errors (measured = the
/// faces answered).
OpeningSummary summarise_answers(const MethodSummary& s, double truth_cut = kMouthOpenRatio);

/// Faces reported on the face-free views, per method.
struct FaceFreeSummary {
  int views = 0;
  int views_with_face = 0;
  int images = 0;
  int images_with_face = 0;
  std::vector<std::string> images_hit;  ///< names of photos with a false face in some view
  std::vector<double> time_ms;
};
FaceFreeSummary summarise_face_free(const EvalRun& run, size_t method);

/// Human open / closed labels against the folder's own 68 points: how closely one cut of their
/// inner-lip gap ratio (FacePoints::mouth_open_ratio > cut = open) follows the labels. Only faces
/// with a human label and points count. Cuts on a 0.01 grid: a finer cut could do a little better.
struct LabelGapAgreement {
  int faces = 0;
  double best_cut =
      0.0;  ///< the cut of 0.00 .. 0.50 (steps of 0.01) that agrees most (the lowest on a tie)
  double best_agreement = 0.0;        ///< share of faces it agrees on
  double agreement_at_default = 0.0;  ///< share at kMouthOpenRatio (0.15)
  double open_below_default =
      0.0;  ///< share of the "open" labels with a ratio <= 0.15 (0 without any)
};
LabelGapAgreement label_gap_agreement(const std::vector<const FaceRecord*>& faces);

/// One accuracy target for one preset on one folder (docs/evaluation.md).
struct TargetCheck {
  std::string target;  ///< e.g. "face found >= 95 %"
  std::string folder;
  double value = 0.0;  ///< measured (share 0..1, or ms)
  double goal = 0.0;
  bool higher_is_better = true;
  bool met = false;
  std::string note;
};
/// Checks the accuracy targets for `method` on the folders named like afw_300w and the
/// mouth-open set (each apart), the face-free views, and the speed budget `budget_ms`.
std::vector<TargetCheck> check_targets(const EvalRun& run, size_t method, double budget_ms = 33.0);

struct ReportOptions {
  std::filesystem::path dir;   ///< created when missing
  int gallery_per_method = 8;  ///< worst faces drawn per folder and vision preset
  std::string command;         ///< the command line, quoted in the report
  /// Methods running the built-in alignment model (the default preset without --model): on the
  /// folders of shipped_model_folders() their figures are marked in-sample.
  std::vector<std::string> in_sample_methods;
};

/// The folders the shipped alignment model was trained on (scripts/train.sh).
const std::vector<std::string>& shipped_model_folders();

/// The files a report writes that are in `dir` now: report.md, report.html, faces_*.csv,
/// gallery/<folder>_<method>_<k>.jpg, plots/<folder>_{nostril,mouth}_ced.png.
std::vector<std::filesystem::path> previous_report_files(const std::filesystem::path& dir);

/// Removes previous_report_files(options.dir), then writes report.md, report.html,
/// plots/*.png, gallery/*.jpg, faces_<folder>.csv into options.dir; nothing else there is
/// touched. Throws mealassist::IoError naming the file that cannot be written.
void write_report(const EvalRun& run, const ReportOptions& options);

/// A duration for people: "51 s", "5.1 s", "0.42 s" (two significant digits below 10 s).
std::string format_seconds(double seconds);

/// A short plain-text summary for the terminal (one line per folder and method).
std::string summary_text(const EvalRun& run);

}  // namespace mealassist::eval
