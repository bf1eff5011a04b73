// The detectors under evaluation behind one interface: mealassist's own (one per preset) and
// the peers (OpenCV Haar, dlib HOG + 68 landmarks). Every output is in the crop's pixels with
// pixel centres on integers, the convention of mealassist::vision's DetectionResult, OpenCV and
// dlib alike (so no method's output is shifted).
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "mealassist/eval/landmarks.hpp"
#include "mealassist/vision/detector.hpp"

namespace mealassist::vision {
struct AlignModel;
}

namespace mealassist::eval {

/// What one method reported on one frame.
struct MethodOutput {
  std::vector<cv::Rect2f> faces;   ///< every face box reported
  std::optional<cv::Rect2f> face;  ///< the face the points below belong to
  std::optional<cv::Point2f> nostril_left, nostril_right, nostril_mid;
  std::optional<cv::Point2f> mouth;      ///< mouth centre
  std::optional<bool> open;              ///< nullopt: the method has no open/closed output
  std::optional<Landmarks68> landmarks;  ///< dlib only
  /// Inner-lip gap / mouth width of the method's own 68 points (derive_points' rule), for
  /// methods that give them (the default preset, dlib).
  std::optional<double> opening;
  std::optional<double> open_score;             ///< the default preset's open score (vision only)
  std::string reason = "ok";                    ///< vision::Reason name, or ok / no_face
  std::optional<cv::RotatedRect> mouth_search;  ///< vision only, for drawing
  int nostril_candidates = 0;                   ///< vision only
  int dark_threshold = 0;                       ///< vision only
  int skin_median_r = 0;                        ///< vision only
  double time_ms = 0.0;                         ///< wall time of the call (filled by the runner)
};

/// A detector under test. `target` (crop pixels) picks among several faces: the one whose
/// box centre is closest to it gets the points (methods with one face ignore it).
class Method {
 public:
  virtual ~Method() = default;
  virtual std::string name() const = 0;
  virtual bool has_nostrils() const = 0;
  virtual bool has_open() const = 0;
  virtual MethodOutput run(const cv::Mat& bgr, cv::Point2f target) = 0;
};

/// mealassist::vision::Detector with DetectorConfig::preset(preset) ("thesis" / "default"),
/// with `align_model` as its alignment model when given (else the built-in one).
std::unique_ptr<Method> make_vision_method(
    const std::string& preset, std::shared_ptr<const vision::AlignModel> align_model = nullptr);
/// The same with a configuration of its own (a preset with fields changed), named `name`.
std::unique_ptr<Method> make_vision_method(const std::string& name, vision::DetectorConfig config);
/// OpenCV Haar cascade (faces only). Throws mealassist::IoError naming a missing file.
std::unique_ptr<Method> make_haar_method(const std::string& cascade_path);
/// dlib HOG + 68 points; nostrils, mouth and open state by derive_points() (the ground
/// truth's own derivation). Throws mealassist::IoError naming a missing file.
std::unique_ptr<Method> make_dlib_method(const std::string& shape_model_path);

}  // namespace mealassist::eval
