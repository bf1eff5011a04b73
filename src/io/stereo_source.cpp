// Frame-pair sources: V4L2 cameras, video files, image folders, the synthetic scene.
#include "mealassist/io/stereo_source.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <random>

#include "mealassist/common/error.hpp"
#include "mealassist/io/image_file.hpp"
#include "mealassist/io/stereo_images.hpp"

namespace mealassist::io {

namespace fs = std::filesystem;

namespace {

double steady_now_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

// ---- two V4L2 cameras ----
class CameraPair final : public StereoSource {
 public:
  CameraPair(std::string left, std::string right, const CameraSettings& s)
      : names_{std::move(left), std::move(right)}, settings_(s) {
    for (int k = 0; k < 2; ++k) open(k);
  }
  std::string describe() const override { return "cameras " + names_[0] + " + " + names_[1]; }
  cv::Size size() const override { return {settings_.width_px, settings_.height_px}; }
  double period_s() const override { return 1.0 / settings_.fps; }
  bool live() const override { return true; }
  bool next(StereoFrame& out) override {
    // Grab both (the exposure moment), then decode both: the pair is as close in time as the
    // two devices allow.
    for (int k = 0; k < 2; ++k) {
      if (!cap_[k].grab())
        throw DeviceError("camera " + names_[k] + " delivered no frame (unplugged or stalled)");
    }
    out.t_s = steady_now_s();
    out.index = index_++;
    if (!cap_[0].retrieve(out.left) || !cap_[1].retrieve(out.right))
      throw DeviceError("camera " + names_[out.left.empty() ? 0 : 1] +
                        ": a frame could not be decoded");
    check_size(out.left, 0);
    check_size(out.right, 1);
    return true;
  }

 private:
  void open(int k) {
    std::error_code ec;
    if (!fs::exists(names_[k], ec))
      throw DeviceError(
          "camera " + names_[k] +
          " does not exist (is it plugged in? `v4l2-ctl --list-devices` lists the cameras)");
    if (!cap_[k].open(names_[k], cv::CAP_V4L2))
      throw DeviceError("camera " + names_[k] +
                        " cannot be opened with V4L2 (busy, or not a capture device; is the user "
                        "in the video group?)");
    cap_[k].set(cv::CAP_PROP_FRAME_WIDTH, settings_.width_px);
    cap_[k].set(cv::CAP_PROP_FRAME_HEIGHT, settings_.height_px);
    cap_[k].set(cv::CAP_PROP_FPS, settings_.fps);
    cap_[k].set(cv::CAP_PROP_BUFFERSIZE, 1);
    const int w = static_cast<int>(cap_[k].get(cv::CAP_PROP_FRAME_WIDTH));
    const int h = static_cast<int>(cap_[k].get(cv::CAP_PROP_FRAME_HEIGHT));
    if (w != settings_.width_px || h != settings_.height_px)
      throw DeviceError("camera " + names_[k] + " gives " + std::to_string(w) + "x" +
                        std::to_string(h) + ", not the configured " +
                        std::to_string(settings_.width_px) + "x" +
                        std::to_string(settings_.height_px));
  }
  void check_size(const cv::Mat& m, int k) const {
    if (m.cols != settings_.width_px || m.rows != settings_.height_px || m.type() != CV_8UC3)
      throw DeviceError("camera " + names_[k] + " delivered a " + std::to_string(m.cols) + "x" +
                        std::to_string(m.rows) + " frame, not " +
                        std::to_string(settings_.width_px) + "x" +
                        std::to_string(settings_.height_px) + " colour");
  }
  std::array<std::string, 2> names_;
  CameraSettings settings_;
  std::array<cv::VideoCapture, 2> cap_;
  std::int64_t index_ = 0;
};

// ---- two video files ----
class VideoPair final : public StereoSource {
 public:
  VideoPair(std::string left, std::string right, double fps)
      : names_{std::move(left), std::move(right)} {
    for (int k = 0; k < 2; ++k) {
      std::error_code ec;
      if (!fs::is_regular_file(names_[k], ec))
        throw IoError(names_[k] + ": not a readable video file");
      if (!cap_[k].open(names_[k], cv::CAP_ANY))
        throw IoError(names_[k] + ": OpenCV cannot read this video");
    }
    const double file_fps = cap_[0].get(cv::CAP_PROP_FPS);
    fps_ = (file_fps > 1.0 && file_fps < 1000.0) ? file_fps : fps;
    size_ = {static_cast<int>(cap_[0].get(cv::CAP_PROP_FRAME_WIDTH)),
             static_cast<int>(cap_[0].get(cv::CAP_PROP_FRAME_HEIGHT))};
  }
  std::string describe() const override { return "videos " + names_[0] + " + " + names_[1]; }
  cv::Size size() const override { return size_; }
  double period_s() const override { return 1.0 / fps_; }
  bool live() const override { return false; }
  bool next(StereoFrame& out) override {
    const bool a = cap_[0].read(out.left), b = cap_[1].read(out.right);
    if (!a || !b) return false;  // the shorter file ends the run
    if (out.left.size() != out.right.size() || out.left.type() != CV_8UC3)
      throw IoError(names_[1] + ": frame " + std::to_string(index_) + " differs in size from " +
                    names_[0]);
    out.index = index_;
    out.t_s = static_cast<double>(index_++) / fps_;
    return true;
  }

 private:
  std::array<std::string, 2> names_;
  std::array<cv::VideoCapture, 2> cap_;
  double fps_ = 30.0;
  cv::Size size_;
  std::int64_t index_ = 0;
};

// ---- two image folders ----
std::string folder_glob(const std::string& arg) {
  std::error_code ec;
  return fs::is_directory(arg, ec) ? (fs::path(arg) / "*").string() : arg;
}

std::vector<std::string> images_only(std::vector<std::string> paths) {
  std::erase_if(paths, [](const std::string& p) {
    std::string ext = fs::path(p).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return ext != ".png" && ext != ".jpg" && ext != ".jpeg" && ext != ".bmp" && ext != ".ppm";
  });
  return paths;
}

class ImagePairs final : public StereoSource {
 public:
  ImagePairs(const std::string& left, const std::string& right, double fps) : fps_(fps) {
    left_ = images_only(expand_glob(folder_glob(left)));
    right_ = images_only(expand_glob(folder_glob(right)));
    if (left_.empty() || right_.empty())
      throw IoError("no .png / .jpg images in " + (left_.empty() ? left : right));
    if (left_.size() != right_.size())
      throw IoError(std::to_string(left_.size()) + " left images but " +
                    std::to_string(right_.size()) + " right images: give pairs");
    const cv::Mat first = load_color_image(left_[0]);
    size_ = first.size();
    what_ = "images " + left + " + " + right;
  }
  std::string describe() const override { return what_; }
  cv::Size size() const override { return size_; }
  double period_s() const override { return 1.0 / fps_; }
  bool live() const override { return false; }
  bool next(StereoFrame& out) override {
    if (index_ >= left_.size()) return false;
    out.left = load_color_image(left_[index_]);
    out.right = load_color_image(right_[index_]);
    if (out.left.size() != size_ || out.right.size() != size_)
      throw IoError(left_[index_] + " / " + right_[index_] + ": not the size of the first image (" +
                    std::to_string(size_.width) + "x" + std::to_string(size_.height) + ")");
    out.index = static_cast<std::int64_t>(index_);
    out.t_s = static_cast<double>(index_++) / fps_;
    return true;
  }

 private:
  std::vector<std::string> left_, right_;
  double fps_;
  cv::Size size_;
  std::size_t index_ = 0;
  std::string what_;
};

}  // namespace

std::optional<std::string> camera_device(const std::string& text) {
  if (text.rfind("/dev/video", 0) == 0) return text;
  if (!text.empty() && text.size() <= 3 &&
      std::all_of(text.begin(), text.end(), [](unsigned char c) { return std::isdigit(c); }))
    return "/dev/video" + text;
  return std::nullopt;
}

std::unique_ptr<StereoSource> open_camera_pair(const std::string& left, const std::string& right,
                                               const CameraSettings& settings) {
  return std::make_unique<CameraPair>(left, right, settings);
}
std::unique_ptr<StereoSource> open_video_pair(const std::string& left, const std::string& right,
                                              double fps) {
  return std::make_unique<VideoPair>(left, right, fps);
}
std::unique_ptr<StereoSource> open_image_pairs(const std::string& left, const std::string& right,
                                               double fps) {
  return std::make_unique<ImagePairs>(left, right, fps);
}

// ---- the synthetic scene ----
SceneSource::SceneSource(SceneScript script, SceneConfig config, double fps)
    : scene_(std::move(script), std::move(config)), fps_(fps) {
  if (!(fps > 0.0 && fps <= 240.0)) throw ConfigError("scene: fps must be in (0, 240]");
}

std::string SceneSource::describe() const { return "scene " + scene_.script().name; }
cv::Size SceneSource::size() const { return scene_.image_size(); }
double SceneSource::next_time_s() const { return static_cast<double>(index_) / fps_; }

bool SceneSource::lost(double t, bool& corrupt) const {
  corrupt = false;
  const double period = 1.0 / fps_;
  bool gone = false;
  for (const SceneEvent& e : scene_.script().events) {
    const double span =
        e.kind == SceneEventKind::camera_stall ? e.duration_s : period * std::max(0, e.count);
    // A pair counts as hit when its time falls in [start, start + span).
    const bool hit = t + 1e-9 >= e.t_s && t < e.t_s + span - 1e-9;
    if (!hit) continue;
    if (e.kind == SceneEventKind::camera_stall || e.kind == SceneEventKind::frame_drop) gone = true;
    if (e.kind == SceneEventKind::frame_corrupt) corrupt = true;
  }
  return gone;
}

bool SceneSource::next(StereoFrame& out) {
  for (;;) {
    const double t = next_time_s();
    if (t > scene_.script().duration_s + 1e-9) return false;
    const std::int64_t index = index_++;
    bool corrupt = false;
    if (lost(t, corrupt)) continue;
    out.index = index;
    out.t_s = t;
    out.corrupt = corrupt;
    out.truth = scene_.render(t, spoon_, out.left, out.right);
    out.has_truth = true;
    if (corrupt) {  // a broken transfer: the pair arrives as noise
      std::mt19937 rng(static_cast<std::uint32_t>(index) * 2654435761u);
      cv::theRNG().state = rng();
      cv::randu(out.left, cv::Scalar::all(0), cv::Scalar::all(255));
      cv::randu(out.right, cv::Scalar::all(0), cv::Scalar::all(255));
    }
    return true;
  }
}

}  // namespace mealassist::io
