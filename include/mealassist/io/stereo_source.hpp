// Where frame pairs come from, behind one small interface: two V4L2 cameras (OpenCV
// VideoCapture, V4L2 backend, both grabbed then both retrieved so the pair is close in time,
// each pair timestamped at grab), two video files, two image folders, or the synthetic stereo
// scene (scene.hpp) with its scripted faults.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <optional>
#include <string>
#include <vector>

#include "mealassist/io/scene.hpp"

namespace mealassist::io {

/// One frame pair. Images are BGR 8-bit of the source's size.
struct StereoFrame {
  cv::Mat left, right;
  double t_s = 0.0;        ///< grab time on the source's clock (s)
  std::int64_t index = 0;  ///< frame number from the start (gaps = frames lost)
  bool corrupt = false;    ///< synthetic scene: this pair was made noise on purpose
  bool has_truth = false;  ///< truth holds the synthetic scene's truth (scene, or its recording)
  SceneTruth truth;        ///< synthetic scene only (never given to perception)
};

/// A source of frame pairs.
class StereoSource {
 public:
  virtual ~StereoSource() = default;
  /// "cameras /dev/video0 + /dev/video2", "scene meal", ...
  virtual std::string describe() const = 0;
  virtual cv::Size size() const = 0;
  /// Nominal time between pairs, s.
  virtual double period_s() const = 0;
  /// True for devices that run on the wall clock (cameras); false for sources that the run
  /// can step through on a simulated clock (scene, files).
  virtual bool live() const = 0;
  /// The next pair (blocking for live sources). false at the end of a file / script. Throws
  /// DeviceError when a camera fails, unplugs or delivers a wrong size, IoError for a file.
  virtual bool next(StereoFrame& out) = 0;
};

/// Camera settings.
struct CameraSettings {
  int width_px = 640;
  int height_px = 480;
  double fps = 30.0;
};

/// Two V4L2 cameras ("/dev/video0" or "0"). Throws DeviceError naming the device when it
/// cannot be opened or does not give the asked size.
std::unique_ptr<StereoSource> open_camera_pair(const std::string& left, const std::string& right,
                                               const CameraSettings& settings);
/// Two video files (same frame count; timestamps from the files' rate, or `fps` when they
/// have none). IoError naming the file when unreadable.
std::unique_ptr<StereoSource> open_video_pair(const std::string& left, const std::string& right,
                                              double fps);
/// Two image folders or globs ("DIR" = every .png/.jpg in it, sorted); pairs by sorted order,
/// timestamps index / fps. IoError when the counts differ or nothing matches.
std::unique_ptr<StereoSource> open_image_pairs(const std::string& left, const std::string& right,
                                               double fps);

/// The synthetic scene as a source, at `fps`, with the script's camera events applied
/// (camera_stall: no pairs for its duration; frame_drop: pairs lost; frame_corrupt: noise).
/// The spoon is drawn where set_spoon() last put it.
class SceneSource final : public StereoSource {
 public:
  SceneSource(SceneScript script, SceneConfig config, double fps = 30.0);
  std::string describe() const override;
  cv::Size size() const override;
  double period_s() const override { return 1.0 / fps_; }
  bool live() const override { return false; }
  bool next(StereoFrame& out) override;

  void set_spoon(const SpoonPose& spoon) { spoon_ = spoon; }
  const SyntheticScene& scene() const { return scene_; }
  /// Time of the pair next() returns next (s).
  double next_time_s() const;

 private:
  bool lost(double t_s, bool& corrupt) const;
  SyntheticScene scene_;
  double fps_;
  std::int64_t index_ = 0;
  SpoonPose spoon_;
  cv::Mat noise_;
};

/// Parses a camera argument: "/dev/videoN", "N" (-> /dev/videoN). Other text is not a camera.
std::optional<std::string> camera_device(const std::string& text);

}  // namespace mealassist::io
