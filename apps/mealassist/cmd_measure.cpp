// mealassist measure: the thesis's 3D accuracy experiment on a simulated camera pair
// (`grid`), or the triangulated chessboard spacing on real pairs (`pairs`).
#include <cstdio>
#include <iostream>
#include <memory>
#include <vector>

#include "commands.hpp"
#include "mealassist/common/args.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/io/calib_file.hpp"
#include "mealassist/io/stereo_images.hpp"
#include "mealassist/io/stereo_plots.hpp"
#include "mealassist/stereo/experiment.hpp"

namespace mealassist::app {

namespace {

using namespace mealassist::stereo;

constexpr double kMaxNoisePx = 10.0;  // --noise range: 0..10 px per frame

const char* kHelp =
    "usage: mealassist measure grid [--calib calib.yaml] [--model angle|pinhole|both] [--out DIR]\n"
    "                               [--noise PX] [--frames N] [--no-quantize] [--seed N]\n"
    "       mealassist measure pairs --calib calib.yaml --left GLOB --right GLOB\n"
    "                               [--board 9x6] [--square 25] [--model angle|pinhole|both]\n"
    "\n"
    "grid: the thesis's experiment (2.4): a 4 x 7 grid at 40 mm on a wall at Z = 400..800 mm,\n"
    "  seen by a simulated camera pair (default: the thesis hardware; --calib: that rig) with\n"
    "  --noise px Gaussian noise per frame (0..10, default 0.25), pixel quantisation, and "
    "--frames\n"
    "  frames averaged per point (default 16). The pair is first calibrated from simulated\n"
    "  chessboard views (0.1 px corners); the models come from that calibration. Prints per Z\n"
    "  the mean and worst |error| in X, Y, Z (mm and % of Z) per model, including the\n"
    "  uncorrected thesis model (linear 2.1/2.2, no distortion correction); writes plots and a\n"
    "  CSV to --out (default out/measure). A distance where a model measured no point shows\n"
    "  \"-\"; the command then exits 1 after printing the table (the experiment is incomplete).\n"
    "pairs: triangulates every chessboard corner of real pairs and compares the spacing of\n"
    "  adjacent corners with --square, per pair and in total (the uncorrected thesis model is\n"
    "  shown last, for comparison). Exits 1 when a model measured no spacing at all.\n"
    "  --square MM: 1 .. 500 mm (default 25).\n";

std::vector<ModelKind> kinds(const std::string& model, bool with_baseline) {
  std::vector<ModelKind> k;
  if (model == "pinhole" || model == "both") k.push_back(ModelKind::kPinhole);
  if (model == "angle" || model == "both") k.push_back(ModelKind::kAngle);
  if (k.empty()) throw UsageError("--model must be angle, pinhole or both, got '" + model + "'");
  if (with_baseline) k.push_back(ModelKind::kAngleThesis);
  return k;
}

// Prints the thesis's table; a distance where no point was measured shows "-" (never a
// made-up 0.00). Returns the worst |error| in % of Z over the measured rows.
double print_table(const std::string& name, const std::vector<GridDistanceResult>& rows) {
  std::printf("\nmodel %s: |error| mean and worst per axis, mm (%% of Z)\n", name.c_str());
  std::printf(
      "  Z[mm] points |  X mean          X worst        |  Y mean          Y worst        |"
      "  Z mean          Z worst\n");
  for (const auto& r : rows) {
    auto cell = [&](double v) {
      if (r.points_measured > 0)
        std::printf(" %6.2f (%.2f%%)", v, v / r.z_mm * 100.0);
      else
        std::printf(" %15s", "-");
    };
    std::printf("  %5.0f  %2d/%2d |", r.z_mm, r.points_measured, r.points_total);
    for (const AxisError* e : {&r.x, &r.y, &r.z}) {
      cell(e->mean_mm);
      cell(e->worst_mm);
      std::printf(e == &r.z ? "\n" : " |");
    }
  }
  double worst = 0;
  for (const auto& r : rows)
    if (r.points_measured > 0) worst = std::max(worst, r.worst_percent_of_z());
  std::printf("  worst |error| of any axis: %.3f %% of Z\n", worst);
  return worst;
}

int measure_grid(const Args& args) {
  const std::string model = args.get_or("model", "both");
  const auto ks = kinds(model, true);
  StereoCalibration truth = thesis_hardware();
  if (auto c = args.get("calib")) truth = io::read_calibration(*c);
  GridExperimentConfig grid;
  grid.detection.noise_px = args.get_double("noise", 0.25);
  grid.detection.frames = args.get_int("frames", 16);
  grid.detection.quantize = !args.has("no-quantize");
  if (!(grid.detection.noise_px >= 0 && grid.detection.noise_px <= kMaxNoisePx))
    throw UsageError("--noise must be 0.." + std::to_string(static_cast<int>(kMaxNoisePx)) +
                     " px, got " + *args.get("noise"));
  if (grid.detection.frames < 1 || grid.detection.frames > 10000)
    throw UsageError("--frames must be 1..10000");
  const int seed = args.get_int("seed", 1);
  grid.seed = static_cast<std::uint64_t>(seed) * 2 + 1;
  SimulatedCalibrationConfig sim;
  sim.seed = static_cast<std::uint64_t>(seed) * 2;
  const ChessboardObservations views = simulate_chessboard_views(truth, sim);
  if (views.left.size() < 5)
    throw Error(
        "the simulated rig (" +
        std::string(args.get("calib") ? "'" + *args.get("calib") + "'" : "thesis hardware") +
        ") sees the whole simulated chessboard in both cameras in only " +
        std::to_string(views.left.size()) + " of " + std::to_string(sim.views) +
        " poses at Z = 350..900 mm; it cannot be calibrated");
  const StereoCalibration calib = calibrate_stereo(views, 5);
  std::printf("simulated rig: %s; L %.2f mm, %dx%d\n",
              args.get("calib") ? args.get("calib")->c_str() : "the thesis hardware",
              truth.angle.baseline_mm, truth.left.width_px, truth.left.height_px);
  std::printf(
      "simulated calibration: %d chessboard views, RMS reprojection %.3f px, epipolar %.3f px\n",
      calib.pairs_used, calib.rms_reprojection_px, calib.rms_epipolar_px);
  std::printf("grid: %dx%d at %.0f mm; noise %.2f px per frame, %s, %d frames averaged, seed %d\n",
              grid.rows, grid.cols, grid.spacing_mm, grid.detection.noise_px,
              grid.detection.quantize ? "quantised to whole pixels" : "not quantised",
              grid.detection.frames, seed);
  const auto obs = simulate_grid(truth, grid);
  std::vector<io::ModelGridResults> results;
  std::string unmeasured;  // "model at Z = ..." for every distance where nothing was measured
  for (ModelKind k : ks) {
    const auto m = make_model(k, calib);
    results.emplace_back(m->name(), evaluate_grid(*m, obs));
    print_table(m->name() + (k == ModelKind::kAngleThesis ? " (thesis baseline)" : " (calibrated)"),
                results.back().second);
    for (const auto& r : results.back().second)
      if (r.points_measured == 0)
        unmeasured += (unmeasured.empty() ? "" : ", ") + m->name() +
                      " at Z = " + std::to_string(static_cast<int>(r.z_mm)) + " mm";
  }
  const std::string out = args.get_or("out", "out/measure");
  std::cout << "\n";
  for (const auto& f : io::write_grid_plots(out, results)) std::cout << "wrote " << f << "\n";
  if (!unmeasured.empty())
    throw Error(
        "the experiment measured no grid point for " + unmeasured +
        " (the grid is outside a camera's view, or every triangulation failed); the table is "
        "incomplete");
  return 0;
}

void print_spacing(const std::string& label, const SpacingStats& s) {
  std::printf(
      "  %-32s %3d spacings  mean %.3f mm  mean|err| %.3f  RMS %.3f  worst %.3f mm  epi %.2f "
      "px%s\n",
      label.c_str(), s.spacings, s.mean_mm, s.mean_abs_error_mm, s.rms_error_mm, s.worst_error_mm,
      s.mean_epipolar_px,
      s.corners_failed ? ("  (" + std::to_string(s.corners_failed) + " corners failed)").c_str()
                       : "");
}

int measure_pairs(const Args& args) {
  const auto calib_path = args.get("calib");
  const auto left = args.get("left"), right = args.get("right");
  if (!calib_path) throw UsageError("measure pairs needs --calib FILE");
  if (!left || !right) throw UsageError("measure pairs needs --left and --right");
  int cols = 0, rows = 0;
  io::parse_board(args.get_or("board", "9x6"), cols, rows);
  const double square = io::parse_square(args.get_or("square", "25"));
  const auto ks = kinds(args.get_or("model", "both"), true);
  const StereoCalibration calib = io::read_calibration(*calib_path);
  const io::StereoImagePairs pairs = io::pair_images(*left, *right);
  const io::DetectedPairs det = io::detect_pairs(pairs, cols, rows, square);
  if (det.observations.width_px != calib.left.width_px ||
      det.observations.height_px != calib.left.height_px)
    throw IoError("the images are " + std::to_string(det.observations.width_px) + "x" +
                  std::to_string(det.observations.height_px) + " but '" + *calib_path +
                  "' was made for " + std::to_string(calib.left.width_px) + "x" +
                  std::to_string(calib.left.height_px));
  for (const auto& s : det.skipped) std::cout << "skipped " << s << "\n";
  if (det.used.empty()) throw Error("no pair shows the board in both images");
  std::string unmeasured;  // models that measured no spacing at all
  for (ModelKind k : ks) {
    const auto m = make_model(k, calib);
    std::printf("\nmodel %s: spacing of adjacent corners vs %.3f mm squares\n", m->name().c_str(),
                square);
    SpacingAccumulator total;
    for (size_t i = 0; i < det.used.size(); ++i) {
      SpacingAccumulator one;
      one.add_board(*m, det.observations.left[i], det.observations.right[i], cols, rows, square);
      total.add_board(*m, det.observations.left[i], det.observations.right[i], cols, rows, square);
      print_spacing(det.used[i], one.stats());
    }
    const SpacingStats t = total.stats();
    print_spacing("TOTAL", t);
    if (t.spacings == 0) {
      std::printf("  no spacing measured: every corner's triangulation failed\n");
      unmeasured += (unmeasured.empty() ? "" : ", ") + m->name();
      continue;
    }
    std::printf("  |mean spacing - square| = %.3f mm\n", std::abs(t.mean_mm - square));
  }
  if (!unmeasured.empty())
    throw Error("model " + unmeasured +
                " measured no corner spacing on any pair (every triangulation failed: is '" +
                *calib_path + "' the calibration of this rig?); the comparison is incomplete");
  return 0;
}

}  // namespace

int cmd_measure(const Argv& argv) {
  const Args args(
      argv,
      {"calib", "model", "out", "noise", "frames", "seed", "left", "right", "board", "square"},
      {"help", "no-quantize"}, {{"-h", "--help"}, {"-o", "--out"}});
  if (args.has("help")) {
    std::cout << kHelp;
    return 0;
  }
  if (args.positional().size() != 1) throw UsageError("measure needs exactly one of: grid, pairs");
  const std::string what = args.positional()[0];
  if (what == "grid") return measure_grid(args);
  if (what == "pairs") return measure_pairs(args);
  throw UsageError("unknown measurement '" + what + "' (grid or pairs)");
}

}  // namespace mealassist::app
