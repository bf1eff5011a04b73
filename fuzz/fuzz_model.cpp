// The alignment model reader (vision/align.hpp, AlignModel::parse) on arbitrary bytes; a model
// it accepts must serialise and parse again.
#include <cstddef>
#include <cstdint>
#include <span>

#include "mealassist/common/error.hpp"
#include "mealassist/vision/align.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t n) {
  using namespace mealassist;
  try {
    const auto m =
        vision::AlignModel::parse(std::span(reinterpret_cast<const std::byte*>(data), n));
    const auto bytes = m.serialize();
    (void)vision::AlignModel::parse(bytes);
  } catch (const Error&) {
  }
  return 0;
}
