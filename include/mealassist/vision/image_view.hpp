// A non-owning view of an interleaved 8-bit, 3-channel image (the vision core never owns or
// loads pixels). OpenCV's cv::Mat is BGR: mealassist::io::view_of(mat) makes a BGR view.
#pragma once

#include <cstddef>
#include <cstdint>

namespace mealassist::vision {

/// Byte order of the three channels of each pixel.
enum class ChannelOrder : std::uint8_t {
  bgr,  ///< byte 0 = blue, 1 = green, 2 = red (OpenCV's default)
  rgb,  ///< byte 0 = red, 1 = green, 2 = blue (V4L2 RGB24, most file formats decoded raw)
};

/// Interleaved 8-bit 3-channel pixels; pixel (x, y) starts at data + y * stride + 3 * x.
struct RgbView {
  const std::uint8_t* data = nullptr;
  int width = 0;           ///< pixels
  int height = 0;          ///< pixels
  std::size_t stride = 0;  ///< bytes from one row to the next (>= 3 * width)
  ChannelOrder order = ChannelOrder::bgr;

  /// True when the view can be read: non-null, positive size, stride >= 3 * width.
  bool valid() const noexcept {
    return data != nullptr && width > 0 && height > 0 &&
           stride >= static_cast<std::size_t>(width) * 3;
  }
  const std::uint8_t* row(int y) const noexcept {
    return data + static_cast<std::size_t>(y) * stride;
  }
};

}  // namespace mealassist::vision
