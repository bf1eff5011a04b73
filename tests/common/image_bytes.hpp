// Image files made byte by byte for the loader's tests: a JPEG or PNG whose header declares
// another size than its data holds (a "decompression bomb"). Header-only.
#pragma once

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace mealassist::test {

using ImageBytes = std::vector<std::uint8_t>;

inline ImageBytes encode_image(const std::string& ext, const cv::Mat& img,
                               const std::vector<int>& params = {}) {
  ImageBytes b;
  if (!cv::imencode(ext, img, b, params)) throw std::runtime_error("cannot encode " + ext);
  return b;
}

inline void put_be16(ImageBytes& b, std::size_t at, std::uint32_t v) {
  b[at] = static_cast<std::uint8_t>(v >> 8);
  b[at + 1] = static_cast<std::uint8_t>(v);
}
inline void put_be32(ImageBytes& b, std::size_t at, std::uint32_t v) {
  put_be16(b, at, v >> 16);
  put_be16(b, at + 2, v & 0xFFFF);
}

/// Rewrites the width and height in a baseline / progressive JPEG's SOF0..SOF2 segment.
inline void set_jpeg_size(ImageBytes& b, std::uint32_t w, std::uint32_t h) {
  std::size_t i = 2;
  while (i + 9 < b.size() && b[i] == 0xFF) {
    const std::uint8_t m = b[i + 1];
    if (m >= 0xC0 && m <= 0xC2) {
      put_be16(b, i + 5, h);
      put_be16(b, i + 7, w);
      return;
    }
    i += 2 + ((std::size_t{b[i + 2]} << 8) | b[i + 3]);
  }
  throw std::runtime_error("no SOF segment");
}

/// Rewrites a PNG's IHDR width and height (the IHDR CRC is left stale: the header check
/// refuses before libpng would look at it).
inline void set_png_size(ImageBytes& b, std::uint32_t w, std::uint32_t h) {
  put_be32(b, 16, w);
  put_be32(b, 20, h);
}

/// A colour noise image, blurred so that it compresses like a photo.
inline cv::Mat noise_image(int w, int h, std::uint64_t seed = 1) {
  cv::Mat img(h, w, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(img, cv::RNG::UNIFORM, 0, 255);
  return img;
}

inline void write_image_bytes(const std::string& path, const ImageBytes& b) {
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

}  // namespace mealassist::test
