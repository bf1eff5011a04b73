// Reading the files the program is given (images, models, calibrations, annotations, peer
// models) safely: only regular files are opened (a FIFO, device or directory is refused
// without blocking), and no file is read past a size limit (docs/reliability.md).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace mealassist::io {

/// Size limits per kind of file, in bytes (docs/reliability.md, "Limits").
inline constexpr std::uintmax_t kMaxImageFileBytes = 256ull << 20;
inline constexpr std::uintmax_t kMaxModelFileBytes = 256ull << 20;
inline constexpr std::uintmax_t kMaxCalibrationFileBytes = 1ull << 20;
inline constexpr std::uintmax_t kMaxAnnotationFileBytes = 256ull << 20;
inline constexpr std::uintmax_t kMaxPeerModelFileBytes = 512ull << 20;

/// The limit in force for a kind whose default is default_bytes: the environment variable
/// MEALASSIST_MAX_FILE_BYTES (a whole number of bytes, read once) overrides every file-size
/// limit when set; throws ConfigError naming it when it is not a number in 1 .. 2^40.
std::uintmax_t file_size_limit(std::uintmax_t default_bytes);

/// Why `path` cannot be read as a file of at most file_size_limit(max_bytes) ("" when it can): "no
/// such file", "is a directory", "is not a regular file (a FIFO, device or socket)", "is larger
/// than N MiB (the limit for ...)". Follows symbolic links; never opens the file.
std::string regular_file_problem(const std::string& path, std::uintmax_t max_bytes);

/// The whole content of a regular file of at most max_bytes. The file is opened without
/// blocking (O_NONBLOCK) and checked with fstat before anything is read, so a FIFO swapped
/// in after a check is still refused. Throws mealassist::IoError "<what> '<path>': <why>".
std::vector<std::uint8_t> read_regular_file(const std::string& path, std::string_view what,
                                            std::uintmax_t max_bytes);
/// The same as text.
std::string read_regular_text(const std::string& path, std::string_view what,
                              std::uintmax_t max_bytes);

/// Nesting that OpenCV's recursive cv::FileStorage parser survives (a calibration nests 3 deep).
inline constexpr int kMaxMarkupDepth = 64;
/// Why a YAML / JSON / XML text nests too deeply to hand to cv::FileStorage ("" when it does
/// not; a 50000-deep `a: [[[...]]]` crashes its parser with a stack overflow). Counted from
/// the bytes: open [ and { (outside quoted strings and # comments), open XML elements, and
/// the indentation of a line (spaces, tabs and "- " items), which may be at most
/// 4 x max_depth columns.
std::string markup_nesting_problem(std::string_view text, int max_depth = kMaxMarkupDepth);

/// Mebibytes, for messages: "256 MiB" (rounded up to a whole MiB; "N bytes" under 1 MiB).
std::string size_text(std::uintmax_t bytes);

}  // namespace mealassist::io
