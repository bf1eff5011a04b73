// Shared helpers of the libFuzzer targets (fuzz/README.md): a private temporary file for the
// readers that take a path, and text from the fuzzer's bytes.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace mealassist::fuzz {

/// A file in $TMPDIR (or /tmp) that this process rewrites for every input, removed at exit.
class ScratchFile {
 public:
  explicit ScratchFile(const char* suffix) {
    const char* dir = std::getenv("TMPDIR");
    path_ = std::string(dir && *dir ? dir : "/tmp") + "/mealassist_fuzz_XXXXXX" + suffix;
    const int fd = mkstemps(path_.data(), static_cast<int>(std::string(suffix).size()));
    if (fd < 0) {
      std::perror("mkstemps");
      std::abort();
    }
    close(fd);
  }
  ~ScratchFile() { std::remove(path_.c_str()); }
  ScratchFile(const ScratchFile&) = delete;
  ScratchFile& operator=(const ScratchFile&) = delete;

  /// Replaces the content with the bytes; returns the path.
  const std::string& write(const std::uint8_t* data, std::size_t n) {
    std::FILE* f = std::fopen(path_.c_str(), "wb");
    if (!f || (n > 0 && std::fwrite(data, 1, n, f) != n)) std::abort();
    std::fclose(f);
    return path_;
  }

 private:
  std::string path_;
};

inline std::string text_of(const std::uint8_t* data, std::size_t n) {
  return std::string(reinterpret_cast<const char*>(data), n);
}

}  // namespace mealassist::fuzz
