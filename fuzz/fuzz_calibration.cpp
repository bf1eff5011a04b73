// The calibration reader (io/calib_file.hpp, read_calibration: cv::FileStorage YAML behind the
// nesting and size checks) on arbitrary bytes as a .yml file.
#include <cstddef>
#include <cstdint>

#include "fuzz_common.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/io/calib_file.hpp"
#include "mealassist/io/checked_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t n) {
  using namespace mealassist;
  static fuzz::ScratchFile file(".yml");
  (void)io::markup_nesting_problem(fuzz::text_of(data, n));
  try {
    (void)io::read_calibration(file.write(data, n));
  } catch (const Error&) {
  }
  return 0;
}
