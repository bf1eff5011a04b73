// Regular files only, read up to a size limit (see checked_file.hpp).
#include "mealassist/io/checked_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <cstring>

#include "mealassist/common/error.hpp"

namespace mealassist::io {

namespace {

std::string kind_problem(const struct stat& st, std::uintmax_t max_bytes) {
  if (S_ISDIR(st.st_mode)) return "is a directory";
  if (!S_ISREG(st.st_mode)) return "is not a regular file (a FIFO, device or socket)";
  if (static_cast<std::uintmax_t>(st.st_size) > max_bytes)
    return "is larger than " + size_text(max_bytes) + " (" +
           size_text(static_cast<std::uintmax_t>(st.st_size)) +
           "), the limit for this kind of file";
  return "";
}

// Closes the descriptor on every way out.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

// Reads at most max_bytes + 1 bytes (a file that grows, or a /proc file that reports size 0,
// is still bounded); throws when it holds more than max_bytes.
std::vector<std::uint8_t> read_bounded(int fd, std::uintmax_t size_hint, std::uintmax_t max_bytes,
                                       const std::string& where) {
  std::vector<std::uint8_t> out;
  out.reserve(static_cast<std::size_t>(std::min(size_hint, max_bytes)));
  std::uint8_t buf[65536];
  for (;;) {
    const ssize_t got = ::read(fd, buf, sizeof buf);
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) throw IoError(where + "read error: " + std::strerror(errno));
    if (got == 0) return out;
    out.insert(out.end(), buf, buf + got);
    if (out.size() > max_bytes)
      throw IoError(where + "is larger than " + size_text(max_bytes) +
                    ", the limit for this kind of file");
  }
}

// One pass over the bytes; `problem` is set at the first place the text nests too deeply.
struct NestingScan {
  NestingScan(std::string_view text, int max) : t(text), max_depth(max) {}
  std::string_view t;
  int max_depth;
  int brackets = 0, elements = 0;
  std::size_t i = 0;
  std::string problem;

  void too_deep(const char* what) {
    problem = "it nests deeper than " + std::to_string(max_depth) + " levels (" + what +
              ", at byte " + std::to_string(i) + "); a calibration file nests 3 deep";
  }
  void line_start() {
    std::size_t j = i;
    while (j < t.size() && (t[j] == ' ' || t[j] == '\t' || t[j] == '-')) ++j;
    if (j - i > static_cast<std::size_t>(4 * max_depth)) too_deep("indentation");
  }
  void skip_quoted() {  // to the closing quote on the same line
    const char q = t[i++];
    while (i < t.size() && t[i] != q && t[i] != '\n') i += (t[i] == '\\' && q == '"') ? 2 : 1;
  }
  void element() {  // at '<'
    const char next = i + 1 < t.size() ? t[i + 1] : '\0';
    if (next == '/')
      --elements;
    else if (std::isalpha(static_cast<unsigned char>(next)) || next == '_')
      ++elements;
    if (elements > max_depth) too_deep("XML elements");
  }
  void step() {
    const char c = t[i];
    if (c == '[' || c == '{') {
      if (++brackets > max_depth) too_deep("[ and {");
    } else if (c == ']' || c == '}') {
      --brackets;
    } else if (c == '"' || c == '\'') {
      skip_quoted();
    } else if (c == '#') {
      while (i < t.size() && t[i] != '\n') ++i;
      return;
    } else if (c == '<') {
      element();
    } else if (c == '>' && i > 0 && t[i - 1] == '/') {
      --elements;  // <empty/>
    }
    if (i < t.size() && t[i] == '\n' && i + 1 < t.size()) {
      ++i;
      line_start();
      return;
    }
    ++i;
  }
  std::string run() {
    line_start();
    while (problem.empty() && i < t.size()) step();
    return problem;
  }
};

}  // namespace

std::string markup_nesting_problem(std::string_view text, int max_depth) {
  return NestingScan(text, max_depth).run();
}

std::string size_text(std::uintmax_t bytes) {
  constexpr std::uintmax_t kMiB = 1ull << 20;
  if (bytes < kMiB) return std::to_string(bytes) + " bytes";
  return std::to_string((bytes + kMiB - 1) / kMiB) + " MiB";
}

std::uintmax_t file_size_limit(std::uintmax_t default_bytes) {
  // Read once: a whole number of bytes, 1 .. 2^40; anything else is refused by the first read.
  static const std::uintmax_t override_bytes = [] {
    const char* text = std::getenv("MEALASSIST_MAX_FILE_BYTES");
    if (text == nullptr || *text == '\0') return std::uintmax_t{0};
    char* end = nullptr;
    errno = 0;
    const unsigned long long v = std::strtoull(text, &end, 10);
    if (errno != 0 || *end != '\0' || v < 1 || v > (1ull << 40))
      throw ConfigError("MEALASSIST_MAX_FILE_BYTES='" + std::string(text).substr(0, 40) +
                        "' must be a whole number of bytes, 1 .. 1099511627776");
    return static_cast<std::uintmax_t>(v);
  }();
  return override_bytes != 0 ? override_bytes : default_bytes;
}

std::string regular_file_problem(const std::string& path, std::uintmax_t max_bytes) {
  max_bytes = file_size_limit(max_bytes);
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    return errno == ENOENT || errno == ENOTDIR ? "no such file" : std::strerror(errno);
  return kind_problem(st, max_bytes);
}

std::vector<std::uint8_t> read_regular_file(const std::string& path, std::string_view what,
                                            std::uintmax_t max_bytes) {
  const std::string where = std::string(what) + " '" + path + "': ";
  max_bytes = file_size_limit(max_bytes);
  if (const std::string p = regular_file_problem(path, max_bytes); !p.empty())
    throw IoError(where + p);
  Fd f{::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY)};
  if (f.fd < 0) throw IoError(where + "cannot open: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(f.fd, &st) != 0) throw IoError(where + "cannot stat: " + std::strerror(errno));
  if (const std::string p = kind_problem(st, max_bytes); !p.empty()) throw IoError(where + p);
  ::fcntl(f.fd, F_SETFL, ::fcntl(f.fd, F_GETFL) & ~O_NONBLOCK);
  return read_bounded(f.fd, static_cast<std::uintmax_t>(st.st_size), max_bytes, where);
}

std::string read_regular_text(const std::string& path, std::string_view what,
                              std::uintmax_t max_bytes) {
  const auto bytes = read_regular_file(path, what, max_bytes);
  return std::string(bytes.begin(), bytes.end());
}

}  // namespace mealassist::io
