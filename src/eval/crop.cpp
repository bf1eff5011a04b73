#include "mealassist/eval/crop.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <opencv2/imgproc.hpp>

#include "mealassist/common/error.hpp"

namespace mealassist::eval {

cv::Point2f CropTransform::apply(cv::Point2f p) const {
  return {static_cast<float>((double(p.x) - window.x + 0.5) * scale - 0.5),
          static_cast<float>((double(p.y) - window.y + 0.5) * scale - 0.5)};
}

cv::Point2f CropTransform::invert(cv::Point2f c) const {
  return {static_cast<float>((c.x + 0.5) / scale - 0.5 + window.x),
          static_cast<float>((c.y + 0.5) / scale - 0.5 + window.y)};
}

cv::Rect2f CropTransform::apply(const cv::Rect2f& r) const {
  // Edges are continuous coordinates: edge e (pixel-centre convention: e - 0.5 is the left
  // edge of pixel e) maps by the same affine map.
  const cv::Point2f a = apply(r.tl()), b = apply(r.br());
  return {a, b};
}

namespace {

void check(const CropConfig& cfg) {
  if (!(cfg.window_scale > 0) || !std::isfinite(cfg.window_scale))
    throw ConfigError("crop window scale must be a positive number, got " +
                      std::to_string(cfg.window_scale));
  if (cfg.out_width <= 0 || cfg.out_height <= 0 || cfg.out_width * 3 != cfg.out_height * 4)
    throw ConfigError("crop output must be 4:3 and non-empty, got " +
                      std::to_string(cfg.out_width) + "x" + std::to_string(cfg.out_height));
}

CropTransform make(int x0, int y0, int w, cv::Size image, const CropConfig& cfg) {
  CropTransform t;
  t.window = cv::Rect(x0, y0, w, w / 4 * 3);
  t.scale = static_cast<double>(cfg.out_width) / w;
  const cv::Rect inside = t.window & cv::Rect(0, 0, image.width, image.height);
  t.outside_frac = 1.0 - static_cast<double>(inside.area()) / t.window.area();
  return t;
}

}  // namespace

CropTransform crop_window(const cv::Rect2f& box, cv::Size image, const CropConfig& cfg) {
  check(cfg);
  const double face_w = std::max<double>(box.width, 0.75 * box.height);
  int w = static_cast<int>(std::lround(cfg.window_scale * face_w / 4.0)) * 4;
  w = std::max(w, 4);
  const double cx = box.x + box.width / 2.0, cy = box.y + box.height / 2.0;
  const int h = w / 4 * 3;
  return make(static_cast<int>(std::lround(cx - w / 2.0)),
              static_cast<int>(std::lround(cy - h / 2.0)), w, image, cfg);
}

std::vector<CropTransform> face_free_views(cv::Size image, const CropConfig& cfg) {
  check(cfg);
  std::vector<CropTransform> v;
  const auto centred = [&](double cx, double cy, double max_w, double max_h) {
    int w = static_cast<int>(std::min(max_w, max_h * 4.0 / 3.0) / 4.0) * 4;
    w = std::max(w, 4);
    const int h = w / 4 * 3;
    v.push_back(make(static_cast<int>(std::lround(cx - w / 2.0)),
                     static_cast<int>(std::lround(cy - h / 2.0)), w, image, cfg));
  };
  const double W = image.width, H = image.height;
  centred(W / 2, H / 2, W, H);
  for (int q = 0; q < 4; ++q)
    centred(W * (q % 2 ? 0.75 : 0.25), H * (q / 2 ? 0.75 : 0.25), W / 2, H / 2);
  return v;
}

cv::Mat render_crop(const cv::Mat& image, const CropTransform& t, const CropConfig& cfg) {
  check(cfg);
  if (image.empty()) throw IoError("render_crop: empty image");
  const cv::Rect full(0, 0, image.cols, image.rows);
  const cv::Rect inside = t.window & full;
  cv::Mat window;
  if (inside.area() == 0) {
    window = cv::Mat(t.window.size(), image.type(), cv::Scalar::all(0));
  } else {
    const int top = inside.y - t.window.y, left = inside.x - t.window.x;
    const int bottom = t.window.br().y - inside.br().y, right = t.window.br().x - inside.br().x;
    if (top || left || bottom || right)
      cv::copyMakeBorder(image(inside), window, top, bottom, left, right,
                         cfg.pad_black ? cv::BORDER_CONSTANT : cv::BORDER_REPLICATE,
                         cv::Scalar::all(0));
    else
      window = image(inside);
  }
  cv::Mat out;
  cv::resize(window, out, cv::Size(cfg.out_width, cfg.out_height), 0, 0,
             t.scale < 1.0 ? cv::INTER_AREA : cv::INTER_LINEAR);
  return out;
}

bool is_grayscale(const cv::Mat& image) {
  if (image.channels() == 1) return true;
  if (image.type() != CV_8UC3 || image.empty()) return false;
  double sum = 0;
  int n = 0;
  const int sx = std::max(1, image.cols / 64), sy = std::max(1, image.rows / 64);
  for (int y = 0; y < image.rows; y += sy) {
    const auto* row = image.ptr<cv::Vec3b>(y);
    for (int x = 0; x < image.cols; x += sx) {
      const cv::Vec3b p = row[x];
      sum += std::abs(int(p[0]) - int(p[1])) + std::abs(int(p[1]) - int(p[2]));
      ++n;
    }
  }
  return n > 0 && sum / n < 3.0;
}

}  // namespace mealassist::eval
