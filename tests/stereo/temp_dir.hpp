// A temporary directory removed at the end of a test.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

namespace mealassist::stereo::testing {

class TempDir {
 public:
  TempDir() {
    std::string tmpl =
        (std::filesystem::temp_directory_path() / "mealassist_stereo_XXXXXX").string();
    if (::mkdtemp(tmpl.data())) path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    if (!path_.empty()) std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string file(const std::string& name) const {
    return (std::filesystem::path(path_) / name).string();
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// The 13 real OpenCV stereo chessboard pairs (left01..14, no 10), or "" when absent.
inline std::string opencv_pairs_dir() {
  for (const std::string& d : {std::string(MEALASSIST_OPENCV_SAMPLES),
                               std::string(MEALASSIST_SHARED_DATA) + "/opencv_stereo_chessboard"})
    if (std::filesystem::exists(d + "/left01.jpg") && std::filesystem::exists(d + "/right14.jpg"))
      return d;
  return "";
}

}  // namespace mealassist::stereo::testing
