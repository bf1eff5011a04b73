// The dlib imglab XML reader (eval/dataset.hpp, parse_imglab).
#include <cstddef>
#include <cstdint>

#include "fuzz_common.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/eval/dataset.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t n) {
  using namespace mealassist;
  try {
    (void)eval::parse_imglab(fuzz::text_of(data, n), "fuzz.xml");
  } catch (const Error&) {
  }
  return 0;
}
