// Image files for the detector: OpenCV imgcodecs with errors a user can act on.
#include "mealassist/io/image_file.hpp"

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <system_error>

#include "mealassist/common/error.hpp"

namespace mealassist::io {

cv::Mat load_color_image(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw IoError("cannot read image '" + path + "': no such file");
  if (std::filesystem::is_directory(path, ec))
    throw IoError("cannot read image '" + path + "': is a directory");
  if (std::filesystem::file_size(path, ec) == 0 && !ec)
    throw IoError("cannot read image '" + path + "': the file is empty");
  cv::Mat raw;
  try {
    raw = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw IoError("cannot read image '" + path + "': " + e.what());
  }
  if (raw.empty())
    throw IoError("cannot read image '" + path +
                  "': unreadable or not an image format OpenCV decodes");
  if (raw.depth() != CV_8U) throw IoError("image '" + path + "' is not 8 bits per channel");
  if (raw.channels() == 1 || raw.channels() == 2)
    throw IoError("image '" + path + "' is grayscale: the detector needs a colour image");
  cv::Mat bgr;
  if (raw.channels() == 4)
    cv::cvtColor(raw, bgr, cv::COLOR_BGRA2BGR);
  else
    bgr = raw;
  // A colour file whose three channels are equal everywhere is grayscale in disguise.
  bool grey = true;
  for (int y = 0; y < bgr.rows && grey; ++y) {
    const auto* p = bgr.ptr<std::uint8_t>(y);
    for (int x = 0; x < bgr.cols; ++x, p += 3)
      if (p[0] != p[1] || p[1] != p[2]) {
        grey = false;
        break;
      }
  }
  if (grey)
    throw IoError("image '" + path +
                  "' is grayscale (its three channels are identical): "
                  "the detector needs a colour image");
  return bgr;
}

vision::RgbView view_of(const cv::Mat& bgr) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw IoError("expected a non-empty 8-bit 3-channel (BGR) image");
  return vision::RgbView{bgr.data, bgr.cols, bgr.rows, bgr.step[0], vision::ChannelOrder::bgr};
}

}  // namespace mealassist::io
