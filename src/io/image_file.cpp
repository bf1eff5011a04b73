// Image files for the detector: OpenCV imgcodecs with errors a user can act on.
#include "mealassist/io/image_file.hpp"

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <system_error>
#include <vector>

#include "mealassist/common/error.hpp"

namespace mealassist::io {

namespace {

using Bytes = std::vector<std::uint8_t>;

bool is_rst(std::uint8_t m) { return m >= 0xD0 && m <= 0xD7; }

}  // namespace

std::string jpeg_structure_problem(const std::uint8_t* b, std::size_t n) {
  if (n < 3 || b[0] != 0xFF || b[1] != 0xD8) return "not a JPEG (no start-of-image marker)";
  const auto truncated = [n] {
    return "truncated JPEG: the file ends (" + std::to_string(n) +
           " bytes) before the end-of-image marker FFD9";
  };
  std::size_t i = 2;
  for (;;) {
    if (i >= n) return truncated();
    if (b[i] != 0xFF)
      return "corrupt JPEG: expected a marker at byte " + std::to_string(i) + ", found garbage";
    while (i < n && b[i] == 0xFF) ++i;  // fill bytes
    if (i >= n) return truncated();
    const std::uint8_t m = b[i++];
    if (m == 0xD9) return {};              // end of image: complete (trailing data ignored)
    if (m == 0x01 || is_rst(m)) continue;  // stand-alone markers
    if (m == 0xD8 || m == 0x00)
      return "corrupt JPEG: unexpected marker at byte " + std::to_string(i - 1);
    if (i + 2 > n) return truncated();
    const std::size_t len = (static_cast<std::size_t>(b[i]) << 8) | b[i + 1];
    if (len < 2)
      return "corrupt JPEG: segment length " + std::to_string(len) + " at byte " +
             std::to_string(i);
    if (len > n - i) return truncated();
    i += len;
    if (m != 0xDA) continue;
    // Entropy-coded scan data: runs until an FF byte followed by a real marker (not a stuffed
    // 00, a restart marker or a fill FF).
    for (;;) {
      const void* ff = i < n ? std::memchr(b + i, 0xFF, n - i) : nullptr;
      if (!ff) return truncated();
      i = static_cast<std::size_t>(static_cast<const std::uint8_t*>(ff) - b);
      if (i + 1 >= n) return truncated();
      const std::uint8_t x = b[i + 1];
      if (x == 0x00 || is_rst(x)) {
        i += 2;
      } else if (x == 0xFF) {
        ++i;
      } else {
        break;  // b[i] is the FF of the next marker
      }
    }
  }
}

std::string png_structure_problem(const std::uint8_t* b, std::size_t n) {
  static constexpr std::uint8_t kSig[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  if (n < 8 || std::memcmp(b, kSig, 8) != 0) return "not a PNG (no PNG signature)";
  const auto truncated = [n] {
    return "truncated PNG: the file ends (" + std::to_string(n) + " bytes) before the IEND chunk";
  };
  std::size_t i = 8;
  bool first = true;
  for (;;) {
    if (n - i < 12) return truncated();  // length, type, CRC
    const std::uint32_t len = (std::uint32_t{b[i]} << 24) | (std::uint32_t{b[i + 1]} << 16) |
                              (std::uint32_t{b[i + 2]} << 8) | std::uint32_t{b[i + 3]};
    const std::uint8_t* type = b + i + 4;
    for (int k = 0; k < 4; ++k) {
      const std::uint8_t c = type[k];
      if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z')))
        return "corrupt PNG: bad chunk type at byte " + std::to_string(i + 4);
    }
    if (first && std::memcmp(type, "IHDR", 4) != 0)
      return "corrupt PNG: the first chunk is not IHDR";
    first = false;
    if (len > 0x7FFFFFFFu)
      return "corrupt PNG: chunk length " + std::to_string(len) + " at byte " + std::to_string(i);
    if (len > n - i - 12) return truncated();
    if (std::memcmp(type, "IEND", 4) == 0) return {};
    i += 12 + std::size_t{len};
  }
}

cv::Mat load_color_image(const std::string& path) {
  const std::string where = "cannot read image '" + path + "': ";
  std::error_code ec;
  const auto st = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(st)) throw IoError(where + "no such file");
  if (std::filesystem::is_directory(st)) throw IoError(where + "is a directory");
  if (!std::filesystem::is_regular_file(st)) throw IoError(where + "not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(where + std::strerror(errno));
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  in.seekg(0, std::ios::beg);
  if (size < 0 || !in) throw IoError(where + "cannot determine its size");
  if (size == 0) throw IoError(where + "the file is empty");
  if (size > std::streamoff{0x7FFFFFFF}) throw IoError(where + "larger than 2 GiB");
  Bytes bytes(static_cast<std::size_t>(size));
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(size));
  if (in.gcount() != size) throw IoError(where + "read error (the file changed while reading?)");
  // A cut-off file decodes "successfully" in libjpeg (grey lower half, a warning on stderr),
  // so the two formats a camera writes are walked segment by segment / chunk by chunk first.
  const std::uint8_t* b = bytes.data();
  const std::size_t n = bytes.size();
  std::string problem;
  if (n >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF)
    problem = jpeg_structure_problem(b, n);
  else if (n >= 8 && b[0] == 0x89 && std::memcmp(b + 1, "PNG", 3) == 0)
    problem = png_structure_problem(b, n);
  if (!problem.empty()) throw IoError(where + problem);
  cv::Mat raw;
  try {
    raw = cv::imdecode(
        cv::Mat(1, static_cast<int>(n), CV_8UC1, bytes.data()),  // n <= 2 GiB - 1, checked above
        cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw IoError(where + e.what());
  }
  if (raw.empty()) throw IoError(where + "unreadable or not an image format OpenCV decodes");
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
