// The checked image loader (io/image_file.hpp) on arbitrary bytes: the header and structure
// walks on the bytes themselves, then the whole loader on the bytes as a file. A refusal is a
// mealassist::Error (or the `why` of try_load_image); anything else escaping is a finding.
#include <cstddef>
#include <cstdint>

#include "fuzz_common.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/io/image_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t n) {
  using namespace mealassist;
  // A small pixel limit keeps decodes within the fuzzer's memory limit; the header checks run
  // against it just the same.
  static const bool limited = (io::set_max_image_pixels(1u << 22), true);
  (void)limited;
  static fuzz::ScratchFile file(".img");

  (void)io::declared_size(data, n);
  (void)io::jpeg_structure_problem(data, n);
  (void)io::png_structure_problem(data, n);

  const std::string& path = file.write(data, n);
  std::string why;
  const cv::Mat m = io::try_load_image_bgr(path, why);
  if (!m.empty()) {
    if (m.type() != CV_8UC3) __builtin_trap();
    (void)io::view_of(m);
  }
  try {
    (void)io::load_image_gray(path);
  } catch (const Error&) {
  }
  return 0;
}
