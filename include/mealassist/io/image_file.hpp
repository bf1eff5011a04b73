// Loading images for the detector (OpenCV imgcodecs), and views of cv::Mat for the pure core.
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "mealassist/vision/image_view.hpp"

namespace mealassist::io {

/// Reads a colour image as 8-bit BGR. Throws mealassist::IoError naming the file when it is
/// missing, unreadable, not an image, empty (0 pixels), or grayscale (one channel, or three
/// identical channels everywhere: the skin rule needs colour).
cv::Mat load_color_image(const std::string& path);

/// A BGR view of an 8-bit 3-channel cv::Mat (no copy; the Mat must outlive the view).
/// Throws mealassist::IoError when the Mat is not CV_8UC3.
vision::RgbView view_of(const cv::Mat& bgr);

}  // namespace mealassist::io
