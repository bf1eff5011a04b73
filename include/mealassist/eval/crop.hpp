// Webcam-like crops: a 4:3 window around an annotated face (face width about 1/window_scale of
// the window), scaled to 640 x 480, with the points moved along. Pixel coordinates with pixel
// centres on integers (the OpenCV / dlib / 0-based 300-W convention).
#pragma once

#include <opencv2/core.hpp>

namespace mealassist::eval {

/// How a face is framed.
struct CropConfig {
  double window_scale = 3.0;  ///< window width / face width (face width = max(box w, 0.75 box h))
  int out_width = 640;        ///< output pixels; the output is always 4:3
  int out_height = 480;
  bool pad_black = false;  ///< outside the photo: false = replicate the border, true = black
};

/// The window in source pixels and the map source -> crop:
///   crop = (src - origin + 0.5) * scale - 0.5   (both axes, the same scale)
/// which is what cv::resize does to pixel centres.
struct CropTransform {
  cv::Rect window;            ///< source pixels (may reach outside the photo)
  double scale = 1.0;         ///< crop pixels per source pixel
  double outside_frac = 0.0;  ///< share of the window's area outside the photo (padded)

  cv::Point2f apply(cv::Point2f src) const;
  cv::Point2f invert(cv::Point2f crop) const;
  cv::Rect2f apply(const cv::Rect2f& src) const;  ///< corners mapped as continuous edges
};

/// The 4:3 window centred on face_box. Its width is a multiple of 4 (so the height is exactly
/// 3/4 of it and both axes share one scale) and at least 4. Throws mealassist::ConfigError
/// when the config is out of range (window_scale <= 0, output not 4:3 or empty).
CropTransform crop_window(const cv::Rect2f& face_box, cv::Size image_size, const CropConfig& cfg);

/// Renders the window: pads (replicate or black), then cv::resize (INTER_AREA when
/// shrinking, INTER_LINEAR when enlarging) to cfg.out_width x cfg.out_height.
cv::Mat render_crop(const cv::Mat& image, const CropTransform& t, const CropConfig& cfg);

/// Views of a face-free photo as 640 x 480 frames: the largest centred 4:3 window, then the
/// four 4:3 quarter windows (top-left, top-right, bottom-left, bottom-right halves).
std::vector<CropTransform> face_free_views(cv::Size image_size, const CropConfig& cfg);

/// True when the picture carries no colour: one channel, or a mean |B-G| + |G-R| below
/// 3 grey levels over a 64 x 64 subsample (JPEG chroma noise on a grey photo stays below ~1).
bool is_grayscale(const cv::Mat& image);

}  // namespace mealassist::eval
