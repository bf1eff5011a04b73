// Loading images for the detector (OpenCV imgcodecs), and views of cv::Mat for the pure core.
#pragma once

#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

#include "mealassist/vision/image_view.hpp"

namespace mealassist::io {

/// The most pixels (width x height) an image may have: 40 000 000 unless the environment
/// variable MEALASSIST_MAX_IMAGE_PIXELS (a whole number, 1 .. 10^10) says otherwise, read once;
/// set_max_image_pixels changes it for this process. The limit is checked from the header
/// (PNG, JPEG, BMP, PNM) before decoding, and after decoding for other formats (OpenCV's own
/// limit, OPENCV_IO_MAX_IMAGE_PIXELS, is set to it before the first decode).
std::uint64_t max_image_pixels();
void set_max_image_pixels(std::uint64_t pixels);

/// Width and height as the header of a PNG, JPEG (its SOFn), BMP or PNM (P1..P6) declares
/// them; {0, 0} for other formats or when the header cannot be read.
struct DeclaredSize {
  std::uint64_t width = 0, height = 0;
};
DeclaredSize declared_size(const std::uint8_t* bytes, std::size_t n);

/// The one checked loader every image read goes through: a regular file (no FIFO or device:
/// refused without blocking) of at most kMaxImageFileBytes, not empty, not a truncated or
/// structurally corrupt JPEG / PNG (see below), within max_image_pixels() (from its header
/// when it has one), decoded by OpenCV as stored (cv::IMREAD_UNCHANGED). Throws
/// mealassist::IoError naming the file and what is wrong in words, also when the decoder
/// fails or runs out of memory.
cv::Mat load_image(const std::string& path);
/// load_image as 8-bit BGR: grey images are expanded, 16-bit ones scaled, alpha dropped
/// (what cv::IMREAD_COLOR gives).
cv::Mat load_image_bgr(const std::string& path);
/// load_image / load_image_bgr that report instead of throwing: an empty Mat, and in `why`
/// what is wrong in words without the file name (for lists that name the file themselves).
/// Also catches std::bad_alloc ("not enough memory ...").
cv::Mat try_load_image(const std::string& path, std::string& why);
cv::Mat try_load_image_bgr(const std::string& path, std::string& why);
/// load_image as 8-bit single-channel grey (what cv::IMREAD_GRAYSCALE gives).
cv::Mat load_image_gray(const std::string& path);

/// Reads a colour image as 8-bit BGR with load_image. Throws mealassist::IoError naming the
/// file for everything load_image refuses, and when it is not 8 bits per channel or
/// grayscale (one channel, or three identical channels everywhere: the skin rule needs
/// colour).
cv::Mat load_color_image(const std::string& path);

/// Walks a JPEG's marker segments and scan data from SOI to EOI (FFD9). Returns "" when the
/// structure is complete (bytes after EOI are ignored), else a message starting "truncated
/// JPEG" (the file ends before its end-of-image marker) or "corrupt JPEG". In scan data an FF
/// byte followed by a byte that is no marker is data (a stray FF), and when the walk loses its
/// way after the first scan but an end-of-image marker follows, the file is left to the
/// decoder (""). Does not decode: damaged entropy-coded data is not detected.
std::string jpeg_structure_problem(const std::uint8_t* bytes, std::size_t n);

/// Walks a PNG's chunks from the signature to IEND. Returns "" when complete, else a message
/// starting "truncated PNG" or "corrupt PNG". CRCs are left to the decoder (libpng).
std::string png_structure_problem(const std::uint8_t* bytes, std::size_t n);

/// A BGR view of an 8-bit 3-channel cv::Mat (no copy; the Mat must outlive the view).
/// Throws mealassist::IoError when the Mat is not CV_8UC3.
vision::RgbView view_of(const cv::Mat& bgr);

}  // namespace mealassist::io
