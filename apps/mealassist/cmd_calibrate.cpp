// mealassist calibrate: stereo chessboard calibration -> one YAML with the pinhole model and
// the fitted angle model.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <utility>

#include "commands.hpp"
#include "mealassist/common/args.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/io/calib_file.hpp"
#include "mealassist/io/stereo_images.hpp"
#include "mealassist/stereo/calibration.hpp"

namespace mealassist::app {

namespace {

constexpr int kMinPairs = 5;
/// Above this RMS reprojection error the result is suspect (the OpenCV sample pairs give
/// 0.20 px; a board size or square side that does not fit the board gives several px).
constexpr double kHighReprojectionPx = 1.0;

/// What to check when few boards are found or the error is high.
std::string board_advice(int cols, int rows) {
  return "is --board " + std::to_string(cols) + "x" + std::to_string(rows) +
         " right? It counts INNER corners per row x per column (a board of 10 x 7 squares is "
         "9x6)";
}

const char* kHelp =
    "usage: mealassist calibrate --left GLOB --right GLOB [--board 9x6] [--square 25] -o "
    "calib.yaml\n"
    "\n"
    "Stereo calibration from chessboard image pairs (OpenCV stereoCalibrate).\n"
    "  --left GLOB     left-camera images, e.g. 'DIR/left*.jpg' (quote it; the program expands "
    "it)\n"
    "  --right GLOB    right-camera images; paired with the left ones by sorted order\n"
    "  --board CxR     inner corners per row x per column (default 9x6)\n"
    "  --square MM     side of one square in mm, 1 .. 500 (default 25)\n"
    "  -o, --out FILE  calibration YAML to write (required)\n"
    "Pairs whose board is not found in both images are named and skipped; at least 5 pairs\n"
    "must remain. Prints the RMS reprojection and epipolar errors and the fitted angle model,\n"
    "and a warning when the board is found in fewer than half the pairs or the RMS\n"
    "reprojection error is above 1 px (a wrong --board or --square?).\n"
    "The result is refused (exit 1, nothing written) when the baseline is under 10 mm (the same\n"
    "images on both sides?), a camera's axis is more than 45 deg from straight ahead (left and\n"
    "right swapped?), or a distortion coefficient is out of bounds.\n";

}  // namespace

int cmd_calibrate(const Argv& argv) {
  const Args args(argv, {"left", "right", "board", "square", "out"}, {"help"},
                  {{"-o", "--out"}, {"-h", "--help"}});
  if (args.has("help")) {
    std::cout << kHelp;
    return 0;
  }
  if (!args.positional().empty())
    throw UsageError("unexpected argument '" + args.positional()[0] + "'");
  const auto left = args.get("left"), right = args.get("right"), out = args.get("out");
  if (!left || !right) throw UsageError("--left and --right are required");
  if (!out) throw UsageError("-o FILE (the calibration to write) is required");
  int cols = 0, rows = 0;
  io::parse_board(args.get_or("board", "9x6"), cols, rows);
  const double square = io::parse_square(args.get_or("square", "25"));

  {  // fail before the slow part when the output cannot be written
    std::error_code ec;
    const auto parent = std::filesystem::path(*out).parent_path();
    if (!parent.empty() && !std::filesystem::is_directory(parent, ec))
      throw IoError("cannot write calibration file '" + *out + "': directory '" + parent.string() +
                    "' does not exist");
  }
  const io::StereoImagePairs pairs = io::pair_images(*left, *right);
  std::cout << "found " << pairs.left.size() << " image pairs; looking for " << cols << "x" << rows
            << " boards\n";
  const io::DetectedPairs det = io::detect_pairs(pairs, cols, rows, square);
  for (const auto& s : det.skipped) std::cout << "  skipped " << s << "\n";
  std::cout << "  " << det.used.size() << " pairs with the board in both images\n";
  if (static_cast<int>(det.used.size()) < kMinPairs)
    throw Error("only " + std::to_string(det.used.size()) + " of " +
                std::to_string(pairs.left.size()) +
                " pairs show the board in both images; calibration needs at least " +
                std::to_string(kMinPairs) + "; " + board_advice(cols, rows));
  // A --board smaller than the board still fits it (8x6 inner corners lie on a 9x6 board),
  // found in most images at a low error but on different parts of the board: look for one
  // more corner per row or per column in the first image where the board was found.
  for (const auto& path : pairs.left) {
    const std::string name = std::filesystem::path(path).filename().string() + " + ";
    if (det.used.empty() || det.used.front().rfind(name, 0) != 0) continue;
    for (const auto& [c, r] : {std::pair{cols + 1, rows}, std::pair{cols, rows + 1}})
      if (io::detect_chessboard(path, c, r).found) {
        std::cerr << "warning: " << path << " shows a board of at least " << c << "x" << r
                  << " inner corners; " << board_advice(cols, rows) << "\n";
        break;
      }
    break;
  }
  if (2 * det.used.size() < pairs.left.size())
    std::cerr << "warning: the " << cols << "x" << rows << " board was found in only "
              << det.used.size() << " of " << pairs.left.size() << " pairs; "
              << board_advice(cols, rows) << "\n";

  const stereo::StereoCalibration calib = stereo::calibrate_stereo(det.observations, kMinPairs);
  const auto& a = calib.angle;
  std::printf("calibrated on %d pairs (%dx%d images)\n", calib.pairs_used, calib.left.width_px,
              calib.left.height_px);
  std::printf(
      "  RMS reprojection error: %.3f px\n  RMS epipolar error:     %.3f px\n"
      "  epipolar error as OpenCV's stereo_calib sample reports it (left + right): %.3f px\n",
      calib.rms_reprojection_px, calib.rms_epipolar_px, calib.opencv_sample_epipolar_px);
  std::fflush(stdout);
  if (calib.rms_reprojection_px > kHighReprojectionPx)
    std::cerr << "warning: the RMS reprojection error " << calib.rms_reprojection_px
              << " px is high (over " << kHighReprojectionPx
              << " px; sharp images of a flat board give well under 0.5 px): "
              << board_advice(cols, rows) << ", and is --square the side of one square?\n";
  std::printf("  left : fx %.2f fy %.2f cx %.2f cy %.2f  k1 %.4f k2 %.4f\n", calib.left.fx_px,
              calib.left.fy_px, calib.left.cx_px, calib.left.cy_px, calib.left.distortion.k1,
              calib.left.distortion.k2);
  std::printf("  right: fx %.2f fy %.2f cx %.2f cy %.2f  k1 %.4f k2 %.4f\n", calib.right.fx_px,
              calib.right.fy_px, calib.right.cx_px, calib.right.cy_px, calib.right.distortion.k1,
              calib.right.distortion.k2);
  std::printf("  angle model: L %.2f mm\n", a.baseline_mm);
  for (const auto* c : {&a.camera1, &a.camera2})
    std::printf("    camera %d (%s): alpha %.3f beta %.3f theta0 %.3f phi0 %.3f roll %.3f deg\n",
                c == &a.camera1 ? 1 : 2, c == &a.camera1 ? "right" : "left", c->alpha_deg,
                c->beta_deg, c->theta0_deg, c->phi0_deg, c->roll_deg);
  // An impossible rig (same images both sides, left and right swapped, a runaway lens fit)
  // is refused here, after the numbers are shown, and nothing is written.
  if (const auto problem = stereo::check_calibration(calib); !problem.ok())
    throw Error("calibration refused, '" + *out + "' not written: " + problem.field + " " +
                problem.what);
  io::write_calibration(*out, calib);
  std::cout << "wrote " << *out << "\n";
  return 0;
}

}  // namespace mealassist::app
