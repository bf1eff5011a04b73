// Image files for the detector: OpenCV imgcodecs with errors a user can act on.
#include "mealassist/io/image_file.hpp"

#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <iomanip>
#include <mutex>
#include <new>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <vector>

#include "mealassist/common/error.hpp"
#include "mealassist/io/checked_file.hpp"

namespace mealassist::io {

namespace {

using Bytes = std::vector<std::uint8_t>;

bool is_rst(std::uint8_t m) { return m >= 0xD0 && m <= 0xD7; }

// Markers that may follow entropy-coded data: EOI, SOS, tables, DNL, SOFn (hierarchical),
// DHP / EXP, APPn and COM. After an FF in scan data, any other byte is data (a stray FF).
bool ends_scan(std::uint8_t m) {
  return (m >= 0xC0 && m <= 0xCF) || m == 0xD9 || (m >= 0xDA && m <= 0xDF) ||
         (m >= 0xE0 && m <= 0xEF) || m == 0xFE;
}

// Index of the FF of the marker that ends the scan data starting at i; n when none does.
std::size_t scan_end(const std::uint8_t* b, std::size_t n, std::size_t i) {
  for (;;) {
    const void* ff = i < n ? std::memchr(b + i, 0xFF, n - i) : nullptr;
    if (!ff) return n;
    i = static_cast<std::size_t>(static_cast<const std::uint8_t*>(ff) - b);
    if (i + 1 >= n) return n;
    if (ends_scan(b[i + 1])) return i;
    ++i;  // stuffed 00, restart marker, fill FF or a stray FF: still scan data
  }
}

bool has_eoi_from(const std::uint8_t* b, std::size_t n, std::size_t from) {
  for (std::size_t i = from; i + 1 < n; ++i)
    if (b[i] == 0xFF && b[i + 1] == 0xD9) return true;
  return false;
}

struct JpegWalk {
  const std::uint8_t* b;
  std::size_t n;
  std::size_t first_scan = 0;  // where the first scan's data starts (0: none yet)

  std::string truncated() const {
    if (first_scan > 0 && has_eoi_from(b, n, first_scan))
      return {};  // lost its way: decoder decides
    return "truncated JPEG: the file ends (" + std::to_string(n) +
           " bytes) before the end-of-image marker FFD9";
  }
  std::string corrupt(const std::string& what) const {
    if (first_scan > 0 && has_eoi_from(b, n, first_scan)) return {};
    return "corrupt JPEG: " + what;
  }
  std::string run();
};

std::string JpegWalk::run() {
  std::size_t i = 2;
  for (;;) {
    if (i >= n) return truncated();
    if (b[i] != 0xFF)
      return corrupt("expected a marker at byte " + std::to_string(i) + ", found garbage");
    while (i < n && b[i] == 0xFF) ++i;  // fill bytes
    if (i >= n) return truncated();
    const std::uint8_t m = b[i++];
    if (m == 0xD9) return {};              // end of image: complete (trailing data ignored)
    if (m == 0x01 || is_rst(m)) continue;  // stand-alone markers
    if (m == 0xD8 || m == 0x00)
      return corrupt("unexpected marker at byte " + std::to_string(i - 1));
    if (i + 2 > n) return truncated();
    const std::size_t len = (static_cast<std::size_t>(b[i]) << 8) | b[i + 1];
    if (len < 2)
      return corrupt("segment length " + std::to_string(len) + " at byte " + std::to_string(i));
    if (len > n - i) return truncated();
    i += len;
    if (m != 0xDA) continue;
    if (first_scan == 0) first_scan = i;
    i = scan_end(b, n, i);
  }
}

std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         p[3];
}
std::uint32_t be16(const std::uint8_t* p) { return (std::uint32_t{p[0]} << 8) | p[1]; }
std::uint32_t le32(const std::uint8_t* p) {
  return (std::uint32_t{p[3]} << 24) | (std::uint32_t{p[2]} << 16) | (std::uint32_t{p[1]} << 8) |
         p[0];
}
std::uint32_t le16(const std::uint8_t* p) { return (std::uint32_t{p[1]} << 8) | p[0]; }

bool is_sof(std::uint8_t m) {
  return m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC;
}

DeclaredSize jpeg_size(const std::uint8_t* b, std::size_t n) {
  std::size_t i = 2;
  while (i + 9 < n && b[i] == 0xFF) {
    while (i < n && b[i] == 0xFF) ++i;
    if (i + 8 >= n) break;
    const std::uint8_t m = b[i++];
    if (m == 0x01 || is_rst(m)) continue;
    if (is_sof(m)) return {be16(b + i + 5), be16(b + i + 3)};
    if (m == 0xDA || m == 0xD9) break;
    i += be16(b + i);
  }
  return {};
}

DeclaredSize bmp_size(const std::uint8_t* b, std::size_t n) {
  if (n < 26) return {};
  if (le32(b + 14) == 12) return {le16(b + 18), le16(b + 20)};  // OS/2 BITMAPCOREHEADER
  const auto w = static_cast<std::int32_t>(le32(b + 18)),
             h = static_cast<std::int32_t>(le32(b + 22));
  const auto mag = [](std::int32_t v) {
    return v < 0 ? std::uint64_t{0} - static_cast<std::uint64_t>(v) : std::uint64_t(v);
  };
  return {mag(w), mag(h)};
}

// The next whole number of a PNM header (whitespace and # comments skipped); 0 when none.
std::uint64_t pnm_number(const std::uint8_t* b, std::size_t n, std::size_t& i) {
  while (i < n && (std::isspace(b[i]) || b[i] == '#')) {
    if (b[i] == '#')
      while (i < n && b[i] != '\n') ++i;
    else
      ++i;
  }
  std::uint64_t v = 0;
  for (int digits = 0; i < n && b[i] >= '0' && b[i] <= '9' && digits < 12; ++i, ++digits)
    v = v * 10 + (b[i] - '0');
  return v;
}

DeclaredSize pnm_size(const std::uint8_t* b, std::size_t n) {
  std::size_t i = 2;
  const std::uint64_t w = pnm_number(b, n, i);
  return {w, pnm_number(b, n, i)};
}

}  // namespace

DeclaredSize declared_size(const std::uint8_t* b, std::size_t n) {
  static constexpr std::uint8_t kPng[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  if (n >= 24 && std::memcmp(b, kPng, 8) == 0 && std::memcmp(b + 12, "IHDR", 4) == 0)
    return {be32(b + 16), be32(b + 20)};
  if (n >= 4 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) return jpeg_size(b, n);
  if (n >= 2 && b[0] == 'B' && b[1] == 'M') return bmp_size(b, n);
  if (n >= 3 && b[0] == 'P' && b[1] >= '1' && b[1] <= '6' && std::isspace(b[2]))
    return pnm_size(b, n);
  return {};
}

std::string jpeg_structure_problem(const std::uint8_t* b, std::size_t n) {
  if (n < 3 || b[0] != 0xFF || b[1] != 0xD8) return "not a JPEG (no start-of-image marker)";
  return JpegWalk{b, n}.run();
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

namespace {

constexpr std::uint64_t kDefaultMaxPixels = 40'000'000;
constexpr std::uint64_t kMostMaxPixels = 10'000'000'000;

std::uint64_t pixels_from_environment() {
  const char* text = std::getenv("MEALASSIST_MAX_IMAGE_PIXELS");
  if (!text || !*text) return kDefaultMaxPixels;
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(text, &end, 10);
  if (errno != 0 || *end != '\0' || v < 1 || v > kMostMaxPixels || text[0] == '-')
    throw ConfigError("MEALASSIST_MAX_IMAGE_PIXELS='" + std::string(text) +
                      "': expected a whole number of pixels from 1 to 10000000000");
  return v;
}

std::atomic<std::uint64_t>& pixel_limit() {
  static std::atomic<std::uint64_t> limit{pixels_from_environment()};
  return limit;
}

// OpenCV reads OPENCV_IO_MAX_IMAGE_PIXELS once, at its first decode: set it before that, so
// formats whose header is not read here are still bounded while decoding.
void limit_opencv_decoder() {
  static std::once_flag once;
  std::call_once(once, [] {
    ::setenv("OPENCV_IO_MAX_IMAGE_PIXELS", std::to_string(max_image_pixels()).c_str(), 1);
  });
}

std::string megapixels(std::uint64_t pixels) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(1) << static_cast<double>(pixels) / 1e6 << " megapixels";
  return os.str();
}

std::string too_many_pixels(std::uint64_t w, std::uint64_t h) {
  return "it is " + std::to_string(w) + " x " + std::to_string(h) + " px (" + megapixels(w * h) +
         "), more than the limit of " + megapixels(max_image_pixels()) +
         " (set MEALASSIST_MAX_IMAGE_PIXELS to change it)";
}

// What went wrong in a cv::Exception from the decoder, in words.
std::string decoder_problem(const cv::Exception& e) {
  if (e.func.find("validateInputImageSize") != std::string::npos)
    return e.err.find("MAX_IMAGE_PIXELS") != std::string::npos
               ? "its header declares more pixels than the limit of " +
                     megapixels(max_image_pixels()) +
                     " (set MEALASSIST_MAX_IMAGE_PIXELS to change it)"
               : "its header declares an impossible size (zero, or wider or taller than the "
                 "decoder allows)";
  if (e.code == cv::Error::StsNoMem) return "not enough memory to decode it";
  return "the decoder failed on it (" + e.err + ")";
}

std::string structure_problem(const Bytes& bytes) {
  const std::uint8_t* b = bytes.data();
  const std::size_t n = bytes.size();
  // A cut-off file decodes "successfully" in libjpeg (grey lower half, a warning on stderr),
  // so the two formats a camera writes are walked segment by segment / chunk by chunk first.
  if (n >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) return jpeg_structure_problem(b, n);
  if (n >= 8 && b[0] == 0x89 && std::memcmp(b + 1, "PNG", 3) == 0)
    return png_structure_problem(b, n);
  return {};
}

cv::Mat decode(Bytes& bytes, const std::string& where) {
  limit_opencv_decoder();
  cv::Mat raw;
  try {
    raw =
        cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1, bytes.data()),  // < 2 GiB
                     cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw IoError(where + decoder_problem(e));
  } catch (const std::bad_alloc&) {
    throw IoError(where + "not enough memory to decode it");
  }
  if (raw.empty()) throw IoError(where + "unreadable or not an image format OpenCV decodes");
  return raw;
}

bool all_grey(const cv::Mat& bgr) {
  for (int y = 0; y < bgr.rows; ++y) {
    const auto* p = bgr.ptr<std::uint8_t>(y);
    for (int x = 0; x < bgr.cols; ++x, p += 3)
      if (p[0] != p[1] || p[1] != p[2]) return false;
  }
  return true;
}

cv::Mat to_8bit(const cv::Mat& raw) {
  if (raw.depth() == CV_8U) return raw;
  cv::Mat out;
  raw.convertTo(out, CV_8U, raw.depth() == CV_16U ? 1.0 / 256 : 1.0);
  return out;
}

}  // namespace

std::uint64_t max_image_pixels() { return pixel_limit().load(); }
void set_max_image_pixels(std::uint64_t pixels) { pixel_limit().store(pixels); }

cv::Mat load_image(const std::string& path) {
  const std::string where = "cannot read image '" + path + "': ";
  Bytes bytes;
  try {
    bytes = read_regular_file(path, "cannot read image", kMaxImageFileBytes);
  } catch (const std::bad_alloc&) {
    throw IoError(where + "not enough memory to read it");
  }
  if (bytes.empty()) throw IoError(where + "the file is empty");
  if (const std::string problem = structure_problem(bytes); !problem.empty())
    throw IoError(where + problem);
  const DeclaredSize d = declared_size(bytes.data(), bytes.size());
  if (d.width * d.height > max_image_pixels())
    throw IoError(where + too_many_pixels(d.width, d.height));
  cv::Mat raw = decode(bytes, where);
  if (raw.total() > max_image_pixels())
    throw IoError(where + too_many_pixels(static_cast<std::uint64_t>(raw.cols),
                                          static_cast<std::uint64_t>(raw.rows)));
  return raw;
}

cv::Mat load_image_bgr(const std::string& path) {
  const cv::Mat raw = to_8bit(load_image(path));
  if (raw.channels() == 3) return raw;
  cv::Mat bgr;
  cv::cvtColor(raw, bgr, raw.channels() == 4 ? cv::COLOR_BGRA2BGR : cv::COLOR_GRAY2BGR);
  return bgr;
}

cv::Mat load_image_gray(const std::string& path) {
  const cv::Mat raw = to_8bit(load_image(path));
  if (raw.channels() == 1) return raw;
  cv::Mat gray;
  cv::cvtColor(raw, gray, raw.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return gray;
}

namespace {

template <class Load>
cv::Mat try_load(const std::string& path, std::string& why, Load load) {
  try {
    return load(path);
  } catch (const IoError& e) {
    const std::string prefix = "cannot read image '" + path + "': ";
    const std::string msg = e.what();
    why = msg.rfind(prefix, 0) == 0 ? msg.substr(prefix.size()) : msg;
  } catch (const std::bad_alloc&) {
    why = "not enough memory to read and convert it";
  }
  return {};
}

}  // namespace

cv::Mat try_load_image(const std::string& path, std::string& why) {
  return try_load(path, why, load_image);
}
cv::Mat try_load_image_bgr(const std::string& path, std::string& why) {
  return try_load(path, why, load_image_bgr);
}

cv::Mat load_color_image(const std::string& path) {
  const cv::Mat raw = load_image(path);
  if (raw.depth() != CV_8U) throw IoError("image '" + path + "' is not 8 bits per channel");
  if (raw.channels() == 1 || raw.channels() == 2)
    throw IoError("image '" + path + "' is grayscale: the detector needs a colour image");
  cv::Mat bgr;
  if (raw.channels() == 4)
    cv::cvtColor(raw, bgr, cv::COLOR_BGRA2BGR);
  else
    bgr = raw;
  // A colour file whose three channels are equal everywhere is grayscale in disguise.
  if (all_grey(bgr))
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
