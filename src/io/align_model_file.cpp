#include "mealassist/io/align_model_file.hpp"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "mealassist/common/error.hpp"
#include "mealassist/io/checked_file.hpp"

namespace mealassist::io {

vision::AlignModel read_align_model(const std::filesystem::path& file) {
  // A regular file of bounded size: `--model /dev/zero` or a FIFO is refused, not read forever.
  const std::vector<std::uint8_t> b = read_regular_file(file.string(), "model", kMaxModelFileBytes);
  try {
    return vision::AlignModel::parse(
        std::as_bytes(std::span<const std::uint8_t>(b.data(), b.size())));
  } catch (const ConfigError& e) {
    throw ConfigError("model " + file.string() + ": " + e.what());
  }
}

}  // namespace mealassist::io
