// Face alignment model files (vision::AlignModel's binary format): the files that
// `mealassist train --out` writes and `detect / evaluate --model` and the benchmarks read.
#pragma once

#include <filesystem>

#include "mealassist/vision/align.hpp"

namespace mealassist::io {

/// Reads a model file: a regular file of at most kMaxModelFileBytes (checked_file.hpp), parsed
/// with vision::AlignModel::parse. Throws mealassist::IoError naming the file when it cannot
/// be read (missing, a FIFO or device, too large), ConfigError naming it when its content is
/// bad.
vision::AlignModel read_align_model(const std::filesystem::path& file);

}  // namespace mealassist::io
