#include "mealassist/io/stereo_images.hpp"

#include <glob.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>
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

namespace {

std::string file_name(const std::string& path) {
  return std::filesystem::path(path).filename().string();
}

// The file name with every run of digits as '#': "left01.jpg" -> "left#.jpg".
std::string name_shape(const std::string& path) {
  std::string s;
  for (char ch : file_name(path)) {
    const bool digit = ch >= '0' && ch <= '9';
    if (!digit)
      s += ch;
    else if (s.empty() || s.back() != '#')
      s += '#';
  }
  return s;
}

// " 'left.jpg' does not fit the names of the others (left01.jpg, ...): --left 'X' leaves it
// out." for the odd ones of `pattern` among `files` (all of them when `only` is empty, else
// only that file); empty when none is odd.
std::string odd_ones_hint(const std::string& flag, const std::string& pattern,
                          const std::vector<std::string>& matches, const std::string& only = {}) {
  const GlobOddOnes odd = glob_odd_ones(pattern, matches);
  std::vector<std::string> named;
  for (const auto& f : odd.files)
    if (only.empty() || f == only) named.push_back(f);
  if (named.empty()) return {};
  std::string example;
  for (const auto& m : matches)
    if (std::find(odd.files.begin(), odd.files.end(), m) == odd.files.end()) {
      example = file_name(m);
      break;
    }
  std::string s = " '" + pattern + "' also matches ";
  for (std::size_t i = 0; i < named.size() && i < 3; ++i)
    s += (i ? ", '" : "'") + file_name(named[i]) + "'";
  if (named.size() > 3) s += " and " + std::to_string(named.size() - 3) + " more";
  s += ", whose name does not fit the others' (" + example + ", ...)";
  if (!odd.narrower.empty())
    s += ": " + flag + " '" + odd.narrower + "' leaves " + (named.size() == 1 ? "it" : "them") +
         " out";
  return s + ".";
}

}  // namespace

GlobOddOnes glob_odd_ones(const std::string& pattern, const std::vector<std::string>& matches) {
  GlobOddOnes out;
  std::map<std::string, std::size_t> count;
  std::string first_shape;
  for (const auto& m : matches) {
    const std::string shape = name_shape(m);
    if (count[shape]++ == 0 && first_shape.empty()) first_shape = shape;
  }
  if (count.size() < 2) return out;
  std::string major = first_shape;
  for (const auto& [shape, n] : count)
    if (n > count[major]) major = shape;
  for (const auto& m : matches)
    if (name_shape(m) != major) out.files.push_back(m);
  // A narrower pattern: the first '*' of the file name part as "[0-9]*", if it then matches
  // exactly the files of the largest group.
  const std::size_t slash = pattern.rfind('/');
  const std::size_t star = pattern.find('*', slash == std::string::npos ? 0 : slash + 1);
  if (star == std::string::npos || major.find('#') == std::string::npos) return out;
  const std::string narrower = pattern.substr(0, star) + "[0-9]*" + pattern.substr(star + 1);
  std::vector<std::string> want;
  for (const auto& m : matches)
    if (name_shape(m) == major) want.push_back(m);
  try {
    if (expand_glob(narrower) == want) out.narrower = narrower;
  } catch (const IoError&) {
    // no match: no suggestion
  }
  return out;
}

StereoImagePairs pair_images(const std::string& left_glob, const std::string& right_glob) {
  StereoImagePairs p{expand_glob(left_glob), expand_glob(right_glob), left_glob, right_glob};
  if (p.left.size() != p.right.size())
    throw IoError("'" + left_glob + "' matches " + std::to_string(p.left.size()) + " files but '" +
                  right_glob + "' matches " + std::to_string(p.right.size()) +
                  "; left and right images are paired by sorted order and must be as many." +
                  odd_ones_hint("--left", left_glob, p.left) +
                  odd_ones_hint("--right", right_glob, p.right));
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
  std::vector<BoardDetection> left, right;
  std::map<std::pair<int, int>, int> sizes;  // (width, height) -> images of that size
  for (size_t i = 0; i < pairs.left.size(); ++i) {
    left.push_back(detect_chessboard(pairs.left[i], cols, rows));
    right.push_back(detect_chessboard(pairs.right[i], cols, rows));
    for (const auto* d : {&left.back(), &right.back()}) ++sizes[{d->width_px, d->height_px}];
  }
  // The size most images have (the first image's on a tie): the odd image is the one named.
  if (!left.empty()) {
    std::pair<int, int> common{left[0].width_px, left[0].height_px};
    for (const auto& [size, n] : sizes)
      if (n > sizes[common]) common = size;
    obs.width_px = common.first;
    obs.height_px = common.second;
  }
  for (size_t i = 0; i < pairs.left.size(); ++i) {
    const BoardDetection& l = left[i];
    const BoardDetection& r = right[i];
    for (const auto* d : {&l, &r}) {
      const bool is_left = d == &l;
      const std::string& file = is_left ? pairs.left[i] : pairs.right[i];
      if (d->width_px != obs.width_px || d->height_px != obs.height_px) {
        const int same = sizes[{obs.width_px, obs.height_px}];
        const std::string glob = is_left ? pairs.left_glob : pairs.right_glob;
        throw IoError("image '" + file + "' is " + std::to_string(d->width_px) + "x" +
                      std::to_string(d->height_px) + " but " + std::to_string(same) + " of the " +
                      std::to_string(2 * pairs.left.size()) + " images are " +
                      std::to_string(obs.width_px) + "x" + std::to_string(obs.height_px) +
                      "; all images must have the same size." +
                      (glob.empty() ? std::string()
                                    : odd_ones_hint(is_left ? "--left" : "--right", glob,
                                                    is_left ? pairs.left : pairs.right, file)));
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
