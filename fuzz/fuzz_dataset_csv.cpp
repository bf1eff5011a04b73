// The mouth-open CSV reader (eval/dataset.hpp, parse_mouth_open_csv).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "fuzz_common.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/eval/dataset.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t n) {
  using namespace mealassist;
  std::vector<eval::CsvProblem> problems;
  try {
    const auto rows = eval::parse_mouth_open_csv(fuzz::text_of(data, n), "fuzz.csv", problems);
    for (const auto& r : rows) (void)eval::derive_points(r.points);
  } catch (const Error&) {
  }
  return 0;
}
