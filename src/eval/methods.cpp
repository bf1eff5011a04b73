#include "mealassist/eval/methods.hpp"

#include <cmath>
#include <limits>

#include "mealassist/io/image_file.hpp"
#include "mealassist/peers/peers.hpp"
#include "mealassist/vision/align.hpp"
#include "mealassist/vision/detector.hpp"

namespace mealassist::eval {

namespace {

double centre_dist2(const cv::Rect2f& r, cv::Point2f p) {
  const double dx = r.x + r.width / 2.0 - p.x, dy = r.y + r.height / 2.0 - p.y;
  return dx * dx + dy * dy;
}

template <class Rects>
int closest(const Rects& rects, cv::Point2f target) {
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < rects.size(); ++i) {
    const double d = centre_dist2(cv::Rect2f(rects[i]), target);
    if (d < best_d) {
      best_d = d;
      best = static_cast<int>(i);
    }
  }
  return best;
}

// The detector's coordinates are already the evaluation's (pixel centres on integers, as in
// OpenCV): only the types change. A whole-pixel rectangle becomes a box the way the peers'
// cv::Rect do.
cv::Point2f to_cv(const vision::PointF& p) {
  return {static_cast<float>(p.x), static_cast<float>(p.y)};
}
cv::Rect2f to_cv(const vision::RectI& r) {
  return {static_cast<float>(r.x), static_cast<float>(r.y), static_cast<float>(r.width),
          static_cast<float>(r.height)};
}

class VisionMethod final : public Method {
 public:
  VisionMethod(const std::string& name, vision::DetectorConfig c)
      : name_(name), detector_(std::move(c)) {}
  std::string name() const override { return name_; }
  bool has_nostrils() const override { return true; }
  bool has_open() const override { return true; }
  MethodOutput run(const cv::Mat& bgr, cv::Point2f) override {
    detector_.detect(io::view_of(bgr), result_);
    const vision::DetectionResult& r = result_;
    MethodOutput o;
    o.reason = std::string(vision::to_string(r.reason));
    o.nostril_candidates = r.candidate_count;
    o.dark_threshold = r.dark_threshold;
    o.skin_median_r = r.skin_median_r;
    if (r.face_found) {
      o.face = to_cv(r.face);
      o.faces.push_back(*o.face);
    }
    if (r.nostrils_found) {
      o.nostril_left = to_cv(r.nostril_left);
      o.nostril_right = to_cv(r.nostril_right);
      o.nostril_mid = to_cv(r.nostril_centre);
    }
    if (r.mouth_searched) {
      const auto& m = r.mouth_search;
      o.mouth_search = cv::RotatedRect(
          to_cv(m.centre),
          cv::Size2f(static_cast<float>(m.width_px), static_cast<float>(m.height_px)),
          static_cast<float>(m.angle_rad * 180.0 / 3.14159265358979323846));
    }
    if (r.mouth_found) o.mouth = to_cv(r.mouth_centre);
    if (r.shape_found)
      o.opening = std::isfinite(r.opening) ? r.opening : vision::derive(r.shape).gap_ratio;
    if (r.shape_found && std::isfinite(r.open_score)) o.open_score = r.open_score;
    // The system's answer to "is there an open mouth to feed": Reason::ok. Anything else
    // (no face, no nostrils, closed, head down) means the spoon stays: counted as "closed".
    o.open = r.reason == vision::Reason::ok;
    return o;
  }

 private:
  std::string name_;
  vision::Detector detector_;
  vision::DetectionResult result_;
};

class HaarMethod final : public Method {
 public:
  explicit HaarMethod(const std::string& path) : haar_(path) {}
  std::string name() const override { return "opencv-haar"; }
  bool has_nostrils() const override { return false; }
  bool has_open() const override { return false; }
  MethodOutput run(const cv::Mat& bgr, cv::Point2f target) override {
    MethodOutput o;
    for (const auto& r : haar_.detect(bgr)) o.faces.emplace_back(r);
    const int i = closest(o.faces, target);
    if (i >= 0) o.face = o.faces[i];
    o.reason = o.face ? "ok" : "no_face";
    return o;
  }

 private:
  peers::HaarFaceDetector haar_;
};

class DlibMethod final : public Method {
 public:
  explicit DlibMethod(const std::string& path) : dlib_(path) {}
  std::string name() const override { return "dlib-hog68"; }
  bool has_nostrils() const override { return true; }
  bool has_open() const override { return true; }
  MethodOutput run(const cv::Mat& bgr, cv::Point2f target) override {
    MethodOutput o;
    const auto found = dlib_.detect(bgr);
    std::vector<cv::Rect2f> boxes;
    for (const auto& f : found) boxes.emplace_back(f.box);
    o.faces = boxes;
    const int i = closest(boxes, target);
    o.open = false;
    if (i < 0) {
      o.reason = "no_face";
      return o;
    }
    o.face = boxes[i];
    Landmarks68 lm;
    for (size_t k = 0; k < 68; ++k) lm[k] = found[i].landmarks[k];
    o.landmarks = lm;
    const FacePoints p = derive_points(lm);
    o.nostril_left = p.nostril_left;
    o.nostril_right = p.nostril_right;
    o.nostril_mid = p.nostril_mid;
    o.mouth = p.mouth_centre;
    o.open = p.mouth_open_ratio > kMouthOpenRatio;
    o.opening = p.mouth_open_ratio;
    return o;
  }

 private:
  peers::DlibFaceLandmarker dlib_;
};

}  // namespace

std::unique_ptr<Method> make_vision_method(const std::string& preset,
                                           std::shared_ptr<const vision::AlignModel> model) {
  vision::DetectorConfig c = vision::DetectorConfig::preset(preset);
  if (model) c.align_model = std::move(model);
  return make_vision_method(preset, std::move(c));
}
std::unique_ptr<Method> make_vision_method(const std::string& name, vision::DetectorConfig config) {
  return std::make_unique<VisionMethod>(name, std::move(config));
}
std::unique_ptr<Method> make_haar_method(const std::string& path) {
  return std::make_unique<HaarMethod>(path);
}
std::unique_ptr<Method> make_dlib_method(const std::string& path) {
  return std::make_unique<DlibMethod>(path);
}

}  // namespace mealassist::eval
