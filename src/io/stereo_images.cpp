#include "mealassist/io/stereo_images.hpp"

#include <glob.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "mealassist/common/error.hpp"
#include "mealassist/common/text.hpp"
#include "mealassist/io/image_file.hpp"

namespace mealassist::io {

std::vector<std::string> expand_glob(const std::string& pattern) {
  std::vector<std::string> out;
  glob_t g{};
  const int rc = ::glob(pattern.c_str(), 0, nullptr, &g);
  if (rc == 0)
    for (size_t i = 0; i < g.gl_pathc; ++i) out.emplace_back(g.gl_pathv[i]);
  ::globfree(&g);
  if (rc != 0 && rc != GLOB_NOMATCH) throw IoError("cannot expand '" + pattern + "' (read error)");
  std::sort(out.begin(), out.end());
  if (out.empty()) throw IoError("no file matches '" + pattern + "'");
  return out;
}

StereoImagePairs pair_images(const std::string& left_glob, const std::string& right_glob) {
  StereoImagePairs p{expand_glob(left_glob), expand_glob(right_glob)};
  if (p.left.size() != p.right.size())
    throw IoError("'" + left_glob + "' matches " + std::to_string(p.left.size()) + " files but '" +
                  right_glob + "' matches " + std::to_string(p.right.size()) +
                  "; left and right images are paired by sorted order and must be as many");
  return p;
}

BoardDetection detect_chessboard(const std::string& path, int cols, int rows) {
  const cv::Mat img = load_image_gray(path);  // the checked loader: never blocks on a FIFO
  BoardDetection d;
  d.width_px = img.cols;
  d.height_px = img.rows;
  std::vector<cv::Point2f> corners;
  d.found = cv::findChessboardCorners(img, cv::Size(cols, rows), corners,
                                      cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
  if (!d.found) return d;
  // Half-size 7 (a 15x15 px search window). OpenCV's sample uses 11 (23x23 px), which on
  // the OpenCV sample pairs reaches into neighbouring squares: a scan of half-sizes 3..11 on
  // those 13 pairs gave the lowest errors at 7 (RMS reprojection 0.444 -> 0.201 px, mean
  // |corner spacing - 25 mm| 0.152 -> 0.117 mm; docs/stereo.md).
  cv::cornerSubPix(img, corners, cv::Size(7, 7), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 0.01));
  for (const auto& c : corners) d.corners.push_back({c.x, c.y});
  return d;
}

DetectedPairs detect_pairs(const StereoImagePairs& pairs, int cols, int rows, double square_mm) {
  DetectedPairs out;
  auto& obs = out.observations;
  obs.board_cols = cols;
  obs.board_rows = rows;
  obs.square_mm = square_mm;
  auto base = [](const std::string& p) { return std::filesystem::path(p).filename().string(); };
  for (size_t i = 0; i < pairs.left.size(); ++i) {
    const BoardDetection l = detect_chessboard(pairs.left[i], cols, rows);
    const BoardDetection r = detect_chessboard(pairs.right[i], cols, rows);
    for (const auto* d : {&l, &r}) {
      const std::string& file = d == &l ? pairs.left[i] : pairs.right[i];
      if (obs.width_px == 0) {
        obs.width_px = d->width_px;
        obs.height_px = d->height_px;
      } else if (d->width_px != obs.width_px || d->height_px != obs.height_px) {
        throw IoError("image '" + file + "' is " + std::to_string(d->width_px) + "x" +
                      std::to_string(d->height_px) + " but the first image is " +
                      std::to_string(obs.width_px) + "x" + std::to_string(obs.height_px) +
                      "; all images must have the same size");
      }
    }
    const std::string name = base(pairs.left[i]) + " + " + base(pairs.right[i]);
    if (!l.found || !r.found) {
      out.skipped.push_back(name + ": no " + std::to_string(cols) + "x" + std::to_string(rows) +
                            " board in the " +
                            (!l.found && !r.found ? "left and right images"
                             : !l.found           ? "left image"
                                                  : "right image"));
      continue;
    }
    obs.left.push_back(l.corners);
    obs.right.push_back(r.corners);
    out.used.push_back(name);
  }
  return out;
}

void parse_board(const std::string& text, int& cols, int& rows) {
  const auto x = text.find_first_of("xX");
  auto whole = [&](const std::string& s, int& v) {
    if (s.empty() || s.size() > 4 || s.find_first_not_of("0123456789") != std::string::npos)
      return false;
    v = std::stoi(s);
    return v >= 2;
  };
  if (x == std::string::npos || !whole(text.substr(0, x), cols) || !whole(text.substr(x + 1), rows))
    throw UsageError("--board needs inner corners as COLSxROWS (e.g. 9x6, each >= 2), got '" +
                     text + "'");
}

double parse_square(const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() ||
      !(v >= kMinSquareMm && v <= kMaxSquareMm))
    throw UsageError("--square is the side of one chessboard square in mm, from 1 to 500; got '" +
                     printable_excerpt(text) + "'");
  return v;
}

}  // namespace mealassist::io
