// Stereo image pairs on disk: glob expansion, pairing, chessboard detection with sub-pixel
// refinement (cv::findChessboardCorners + cv::cornerSubPix).
#pragma once

#include <string>
#include <vector>

#include "mealassist/stereo/calibration.hpp"

namespace mealassist::io {

/// Expands a shell glob (the program does it, so quoted patterns work); sorted. Throws
/// IoError naming the pattern when nothing matches. A plain existing path matches itself.
std::vector<std::string> expand_glob(const std::string& pattern);

/// Files a glob matched whose names do not fit the others': names compared with every run of
/// digits as one symbol, the largest group is the pattern's intent ("left01.jpg", "left02.jpg")
/// and the rest are odd ("left.jpg", "left_intrinsics.yml"). `narrower` is a pattern that
/// matches exactly the largest group (the first `*` of the file name made `[0-9]*`), when one
/// does ("DIR/left[0-9]*.jpg"); empty otherwise.
struct GlobOddOnes {
  std::vector<std::string> files;
  std::string narrower;
};
GlobOddOnes glob_odd_ones(const std::string& pattern, const std::vector<std::string>& matches);

/// Left and right image paths paired by sorted order. Throws IoError when the counts differ
/// (naming the files whose names do not fit the others', and a narrower glob when there is one).
struct StereoImagePairs {
  std::vector<std::string> left;
  std::vector<std::string> right;
  std::string left_glob, right_glob;  ///< the patterns they came from (for messages)
};
StereoImagePairs pair_images(const std::string& left_glob, const std::string& right_glob);

/// Chessboard corners in one image. found is false when the board was not found.
struct BoardDetection {
  bool found = false;
  int width_px = 0, height_px = 0;
  std::vector<stereo::PixelPoint> corners;
};

/// Reads the image (IoError naming it when unreadable) and looks for a cols x rows board.
BoardDetection detect_chessboard(const std::string& path, int cols, int rows);

/// Boards detected in every pair. Pairs where a board is missing in either image are
/// skipped and named in `skipped` ("left01.jpg + right01.jpg: no board in the right image").
/// Every image must have the size most of them have (the first image's on a tie), else IoError
/// naming the file, and the narrower glob when its name does not fit the others' either.
struct DetectedPairs {
  stereo::ChessboardObservations observations;
  std::vector<std::string> used;     ///< "left.jpg + right.jpg" of each used pair
  std::vector<std::string> skipped;  ///< reason per skipped pair
};
DetectedPairs detect_pairs(const StereoImagePairs& pairs, int cols, int rows, double square_mm);

/// The chessboard's square side in mm (--square): kMinSquareMm .. kMaxSquareMm. Throws
/// UsageError in words otherwise (a side of 1e10 mm would give a 4.4e10 mm baseline, 1e308
/// or 1e-300 an OpenCV assertion).
inline constexpr double kMinSquareMm = 1.0;
inline constexpr double kMaxSquareMm = 500.0;
double parse_square(const std::string& text);

/// Parses "9x6" (inner corners per row x per column). Throws UsageError otherwise.
void parse_board(const std::string& text, int& cols, int& rows);

}  // namespace mealassist::io
