// Loading images for the detector (OpenCV imgcodecs), and views of cv::Mat for the pure core.
#pragma once

#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

#include "mealassist/vision/image_view.hpp"

namespace mealassist::io {

/// Reads a colour image as 8-bit BGR. Throws mealassist::IoError naming the file when it is
/// missing, a directory, unreadable, empty (0 bytes), not an image, a truncated or
/// structurally corrupt JPEG / PNG (see below), or grayscale (one channel, or three identical
/// channels everywhere: the skin rule needs colour).
cv::Mat load_color_image(const std::string& path);

/// Walks a JPEG's marker segments and scan data from SOI to EOI (FFD9). Returns "" when the
/// structure is complete (bytes after EOI are ignored), else a message starting "truncated
/// JPEG" or "corrupt JPEG". Does not decode: damaged entropy-coded data is not detected.
std::string jpeg_structure_problem(const std::uint8_t* bytes, std::size_t n);

/// Walks a PNG's chunks from the signature to IEND. Returns "" when complete, else a message
/// starting "truncated PNG" or "corrupt PNG". CRCs are left to the decoder (libpng).
std::string png_structure_problem(const std::uint8_t* bytes, std::size_t n);

/// A BGR view of an 8-bit 3-channel cv::Mat (no copy; the Mat must outlive the view).
/// Throws mealassist::IoError when the Mat is not CV_8UC3.
vision::RgbView view_of(const cv::Mat& bgr);

}  // namespace mealassist::io
