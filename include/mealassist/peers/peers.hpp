// The detectors a user would pick instead of mealassist's own: OpenCV's Haar cascade and
// dlib's HOG face detector with its 68-point shape predictor. Used by `mealassist evaluate`
// and the vision benchmark, never on the robot's control path. Pixel coordinates, image frame.
#pragma once

#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace mealassist::peers {

/// OpenCV Haar cascade, run as detectMultiScale(scale 1.1, 3 neighbours, min 60x60) on the
/// grayscale image. OpenCV runs it on its own thread pool: call cv::setNumThreads(1) first for
/// single-threaded figures (the benchmarks and `mealassist evaluate` do). Not thread-safe.
class HaarFaceDetector {
 public:
  /// Throws mealassist::IoError naming the file when the cascade cannot be loaded.
  explicit HaarFaceDetector(const std::string& cascade_path);
  ~HaarFaceDetector();
  HaarFaceDetector(HaarFaceDetector&&) noexcept;
  HaarFaceDetector& operator=(HaarFaceDetector&&) noexcept;
  /// bgr: 8-bit 3-channel image. Returns face boxes in pixels.
  std::vector<cv::Rect> detect(const cv::Mat& bgr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One dlib face: HOG box and the 68 landmarks (iBUG 300-W order, 0-based indices).
struct DlibFace {
  cv::Rect box;
  std::array<cv::Point2f, 68> landmarks;
};

/// dlib frontal face detector (HOG, no upsampling: faces below ~80x80 px are missed) +
/// shape_predictor_68_face_landmarks. Single-threaded. Not thread-safe (reuses buffers).
class DlibFaceLandmarker {
 public:
  /// Throws mealassist::IoError naming the file when the shape model cannot be loaded.
  explicit DlibFaceLandmarker(const std::string& shape_model_path);
  ~DlibFaceLandmarker();
  DlibFaceLandmarker(DlibFaceLandmarker&&) noexcept;
  DlibFaceLandmarker& operator=(DlibFaceLandmarker&&) noexcept;
  /// bgr: 8-bit 3-channel image. Faces found, each with its landmarks.
  std::vector<DlibFace> detect(const cv::Mat& bgr);
  /// Only the HOG boxes (no landmarks), for timing the detector alone.
  std::vector<cv::Rect> detect_boxes(const cv::Mat& bgr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mealassist::peers
