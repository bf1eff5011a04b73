// mealassist train: trains the default preset's face alignment (vision/align.hpp) on labelled
// faces and face-free photos; writes the model file that the build links in
// (src/vision/models/face_align.bin).
#include <filesystem>
#include <fstream>
#include <iostream>
#include <opencv2/core.hpp>
#include <set>
#include <string>
#include <tuple>

#include "commands.hpp"
#include "mealassist/common/args.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/eval/dataset.hpp"
#include "mealassist/eval/train.hpp"

namespace fs = std::filesystem;

namespace mealassist::app {

namespace {
const char* kHelp =
    "usage: mealassist train --dataset DIR [--dataset DIR ...] --negatives PATH [...] --out FILE\n"
    "\n"
    "Trains the face alignment of the default detector preset: every face with 68 points (300-W\n"
    ".pts or the mouth-open CSV) cropped like `mealassist evaluate` does, mirrored too; a cascade\n"
    "of ridge regressions from the thesis's skin rectangle to the 68 points, then (with\n"
    "--tree-levels) an ensemble of regression trees on pixel differences (dlib's trainer); a face\n"
    "score against face-free photos; an open/closed score from the folders' open labels. Rebuild\n"
    "after writing src/vision/models/face_align.bin to use it.\n"
    "\n"
    "options:\n"
    "  --dataset DIR        a folder of labelled faces (repeatable)\n"
    "  --negatives PATH     a face-free photo or folder of them (repeatable, at least one)\n"
    "  --out FILE           the model file to write\n"
    "  --limit N            at most N >= 1 faces per folder (default: all)\n"
    "  --stages N           global regression stages (default: 3)\n"
    "  --local-stages N     local stages after them (default: 0)\n"
    "  --patch N, --cell N  face descriptor: N x N grey samples, cells of N x N (default: 32, 4)\n"
    "  --synthetic N        drawn faces added to the training crops (default: 300)\n"
    "  --mouth-patch N      mouth descriptor grid, cells of 4 (default: 16)\n"
    "  --mouth-scale S      mouth window side / mouth-corner distance (default: 1.6)\n"
    "  --starts N           starting windows per crop (default: 6)\n"
    "  --ridge R            ridge weight, relative (default: 0.02)\n"
    "  --keep-faces F       share of aligned training faces above the face threshold (default: "
    "0.97)\n"
    "  --window-scale S     crop window width / face width (default: 3.0, as evaluate)\n"
    "  --align-window S     alignment window side / RMS spread of the points (default: 2.5)\n"
    "  --augment N          turned / blurred / re-exposed copies per crop (default: 2)\n"
    "  --spoon F            share of those copies with a spoon and arm drawn across the lower\n"
    "                       face (0..1; default: 0)\n"
    "  --no-mirror          do not add mirrored crops\n"
    "  --skip-fold K/N      leave out fold K of N of every folder (faces of one photo share a "
    "fold;\n"
    "                       evaluate the model on them with `evaluate --model FILE --fold K/N`)\n"
    "  --tree-levels N      levels of regression trees after the stages (default: 12; 0 = none)\n"
    "  --trees N            trees per level (default: 300)\n"
    "  --tree-depth N       tree depth (default: 4)\n"
    "  --leaf-components N  each tree level's leaves as N coefficients on the level's N\n"
    "                       principal directions (0 = the 136 offsets themselves; also for\n"
    "                       a refitted model's kept trees; default: 32)\n"
    "  --lip-leaf-components N  the same for the lip trees (0 = the 40 offsets; default: 16)\n"
    "  --tree-pool N        feature pixels per level (default: 400)\n"
    "  --tree-starts N      starting windows per crop given to the tree trainer (default: 3)\n"
    "  --tree-oversampling N  dlib's extra starting shapes per window (default: 10)\n"
    "  --tree-nu X, --tree-splits N  shrinkage (default: 0.1), split tests per node (default: 20)\n"
    "  --threads N          tree-training threads (default: 2)\n"
    "  --face-parts 0|1     the face score also reads the eyes, nose and mouth (default: 1)\n"
    "  --open-shape 0|1     the open score also reads the lip points' shape (default: 1)\n"
    "  --opening 0|1        train the opening regressor (inner-lip gap / mouth width) on the\n"
    "                       faces with human 68-point annotations and the drawn faces (default: "
    "1)\n"
    "  --opening-patch N    the opening descriptor's grid, cells of 4 (default: 32)\n"
    "  --opening-scale S    its square's side / mouth-corner distance (default: 1.0)\n"
    "  --opening-ridge R    the opening regressor's ridge weight, relative (default: 0.02)\n"
    "  --opening-open-weight W  --lip-open-weight's weight for the opening regressor's and\n"
    "                       the opening trees' mouths (default: 1)\n"
    "  --opening-trees N    boosted regression trees on the mouth's pixel differences that\n"
    "                       correct the opening after the regressor (0 = none; default: 200)\n"
    "  --opening-tree-depth N, --opening-tree-pool N, --opening-tree-splits N\n"
    "                       their depth (default: 4), feature pixels (400), pixel pairs tried\n"
    "                       per split (40)\n"
    "  --opening-tree-nu X, --opening-tree-radius R, --opening-tree-min-leaf N,\n"
    "  --opening-tree-subsample F\n"
    "                       shrinkage (0.1), feature pixels within R mouth widths of their\n"
    "                       anchor (0.3), mouths per side of a split (10), share of the mouths\n"
    "                       each tree is fitted on (1)\n"
    "  --opening-tree-raise X  the most they may raise an opening (0..1; default 0: they\n"
    "                       only lower it)\n"
    "  --scan-gates N       train N scan gates (at most the global stages; 0 = none): gate k\n"
    "                       scores a scan window on stage k's input and turns most non-face\n"
    "                       windows away early (default: 2)\n"
    "  --gate-keep K        share of the training crops that must keep a good scan window\n"
    "                       through each gate (default: 0.99)\n"
    "  --lip-levels N       lip tree levels, a second tree cascade on the 20 mouth points at\n"
    "                       mouth resolution, run on the found face (0 = none; default: 10)\n"
    "  --lip-trees N        lip trees per level (default: 200)\n"
    "  --lip-oversampling N  dlib's extra starting shapes per lip window (default: 10)\n"
    "  --lip-open-weight W  a mouth with human 68 points open wider than a ratio of 0.15\n"
    "                       counts up to W times in the lip trees' training (W from a ratio of\n"
    "                       0.30; default: 1, every mouth once)\n"
    "  --lip-scale S        the lip window's side / mouth-corner distance (default: 1.6)\n"
    "  --lip-machine-points 0|1  the lip trees learn from points a program gave (the mouth-open\n"
    "                       set's) too (default: 1)\n"
    "  --refit-open MODEL   keep MODEL's stages, trees and face score; train its lip trees,\n"
    "                       open score, opening regressor, opening trees and scan gates\n"
    "                       again on these folders (crop, start and seed options apply as\n"
    "                       in training, the window geometry is MODEL's; stage / tree / face\n"
    "                       options are not used, --negatives only by the gate)\n"
    "  --refit-gates 0|1    with --refit-open: train the scan gates again (1, default) or keep\n"
    "                       MODEL's (0)\n"
    "  --refit-face 0|1     with --refit-open: train the face score again too (needs\n"
    "                       --negatives; default: 0, keep MODEL's)\n"
    "  --refit-lips 0|1     with --refit-open: train the lip trees again (1, default) or keep\n"
    "                       MODEL's (0)\n"
    "  --refine N           refine each start's points N passes before the open score and the\n"
    "                       opening regressor, as the detector refines a found face's\n"
    "                       (default: 1, the default preset's align_refine_passes; 0..4)\n"
    "  --seed N             random seed (default: 7)\n";
// A 0|1 option (`fallback` when it is not given); anything else is a UsageError naming it.
bool zero_or_one(const Args& a, const std::string& flag, bool fallback) {
  const int v = a.get_int(flag, fallback ? 1 : 0);
  if (v != 0 && v != 1) throw UsageError("--" + flag + " must be 0 or 1");
  return v == 1;
}

// The training's settings from the options (a UsageError names one missing or out of
// range); --out, which the caller reads, is checked to be given.
eval::TrainOptions train_options(const Args& a) {
  eval::TrainOptions o;
  for (const auto& d : a.get_all("dataset")) o.datasets.emplace_back(d);
  for (const auto& d : a.get_all("negatives")) o.negatives.emplace_back(d);
  if (o.datasets.empty()) throw UsageError("train: give at least one --dataset DIR");
  if (o.negatives.empty() && !a.get("refit-open"))
    throw UsageError("train: give at least one --negatives PATH (not needed with --refit-open)");
  if (!a.get("out")) throw UsageError("train: give --out FILE");
  o.limit = a.get_int("limit", 0);
  o.stages = a.get_int("stages", o.stages);
  o.starts = a.get_int("starts", o.starts);
  o.ridge = a.get_double("ridge", o.ridge);
  o.keep_faces = a.get_double("keep-faces", o.keep_faces);
  o.crop.window_scale = a.get_double("window-scale", o.crop.window_scale);
  o.seed = static_cast<unsigned>(a.get_int("seed", static_cast<int>(o.seed)));
  o.mirror = !a.has("no-mirror");
  o.align_window = a.get_double("align-window", o.align_window);
  o.augment = a.get_int("augment", o.augment);
  o.spoon = a.get_double("spoon", o.spoon);
  if (!(o.spoon >= 0 && o.spoon <= 1)) throw UsageError("train: --spoon must be 0..1");
  o.local_stages = a.get_int("local-stages", o.local_stages);
  o.patch = a.get_int("patch", o.patch);
  o.synthetic = a.get_int("synthetic", o.synthetic);
  if (o.synthetic < 0 || o.synthetic > 100000)
    throw UsageError("train: --synthetic must be 0..100000");
  o.cell = a.get_int("cell", o.cell);
  o.mouth_patch = a.get_int("mouth-patch", o.mouth_patch);
  o.mouth_scale = a.get_double("mouth-scale", o.mouth_scale);
  o.tree_levels = a.get_int("tree-levels", o.tree_levels);
  o.trees = a.get_int("trees", o.trees);
  o.leaf_components = a.get_int("leaf-components", o.leaf_components);
  o.lip_leaf_components = a.get_int("lip-leaf-components", o.lip_leaf_components);
  o.tree_depth = a.get_int("tree-depth", o.tree_depth);
  o.tree_pool = a.get_int("tree-pool", o.tree_pool);
  o.tree_starts = a.get_int("tree-starts", o.tree_starts);
  o.tree_oversampling = a.get_int("tree-oversampling", o.tree_oversampling);
  o.tree_nu = a.get_double("tree-nu", o.tree_nu);
  o.tree_splits = a.get_int("tree-splits", o.tree_splits);
  o.threads = a.get_int("threads", o.threads);
  o.face_parts = zero_or_one(a, "face-parts", o.face_parts);
  o.open_shape = zero_or_one(a, "open-shape", o.open_shape);
  o.opening = zero_or_one(a, "opening", o.opening);
  o.opening_patch = a.get_int("opening-patch", o.opening_patch);
  o.opening_scale = a.get_double("opening-scale", o.opening_scale);
  o.opening_ridge = a.get_double("opening-ridge", o.opening_ridge);
  eval::OpeningTreeOptions& ot = o.opening_trees;
  ot.trees = a.get_int("opening-trees", ot.trees);
  ot.depth = a.get_int("opening-tree-depth", ot.depth);
  ot.pool = a.get_int("opening-tree-pool", ot.pool);
  ot.splits = a.get_int("opening-tree-splits", ot.splits);
  ot.nu = a.get_double("opening-tree-nu", ot.nu);
  ot.radius = a.get_double("opening-tree-radius", ot.radius);
  ot.min_leaf = a.get_int("opening-tree-min-leaf", ot.min_leaf);
  ot.subsample = a.get_double("opening-tree-subsample", ot.subsample);
  ot.raise = a.get_double("opening-tree-raise", ot.raise);
  try {
    eval::check(ot);
  } catch (const ConfigError& e) {
    throw UsageError(e.what());
  }
  o.lip_levels = a.get_int("lip-levels", o.lip_levels);
  o.lip_trees = a.get_int("lip-trees", o.lip_trees);
  o.lip_oversampling = a.get_int("lip-oversampling", o.lip_oversampling);
  o.lip_open_weight = a.get_int("lip-open-weight", o.lip_open_weight);
  o.opening_open_weight = a.get_int("opening-open-weight", o.opening_open_weight);
  o.lip_scale = a.get_double("lip-scale", o.lip_scale);
  o.lip_machine_points = zero_or_one(a, "lip-machine-points", o.lip_machine_points);
  o.refit_gates = zero_or_one(a, "refit-gates", o.refit_gates);
  o.refit_face = zero_or_one(a, "refit-face", o.refit_face);
  o.refit_lips = zero_or_one(a, "refit-lips", o.refit_lips);
  if (!o.refit_lips && !a.get("refit-open"))
    throw UsageError("train: --refit-lips 0 needs --refit-open MODEL");
  if (o.refit_face && !a.get("refit-open"))
    throw UsageError("train: --refit-face 1 needs --refit-open MODEL");
  if (o.refit_face && o.negatives.empty())
    throw UsageError("train: --refit-face 1 needs at least one --negatives PATH");
  o.refine_passes = a.get_int("refine", o.refine_passes);
  if (o.refine_passes < 0 || o.refine_passes > 4) throw UsageError("train: --refine must be 0..4");
  o.scan_gates = a.get_int("scan-gates", o.scan_gates);
  if (o.scan_gates < 0 || o.scan_gates > 8) throw UsageError("train: --scan-gates must be 0..8");
  o.gate_keep = a.get_double("gate-keep", o.gate_keep);
  if (!(o.gate_keep > 0 && o.gate_keep <= 1))
    throw UsageError("train: --gate-keep must be in (0, 1]");
  if (const auto f = a.get("refit-open")) {
    o.refit_open = *f;
    std::error_code ec;
    if (!fs::is_regular_file(o.refit_open, ec))
      throw IoError("train: --refit-open " + *f + ": no such model file");
  }
  if (const auto f = a.get("skip-fold"))
    std::tie(o.skip_fold, o.folds) = eval::parse_fold(*f, "--skip-fold");
  if (o.augment < 0 || o.augment > 16) throw UsageError("train: --augment must be 0..16");
  if (a.get("limit") && o.limit < 1)  // 0 would mean "no face"; leaving --limit out means all
    throw UsageError("train: --limit must be at least 1, got " + a.get_or("limit", "") +
                     " (leave --limit out to take every face)");
  return o;
}

// Fails now, not after the training, when the model cannot be written there.
void check_out_folder(const std::string& out) {
  const fs::path dir =
      fs::path(out).parent_path().empty() ? fs::path(".") : fs::path(out).parent_path();
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw IoError("train: --out folder " + dir.string() + " does not exist");
}

// The options of `mealassist train` that take a value.
std::set<std::string> train_value_flags() {
  return {"dataset",
          "negatives",
          "out",
          "limit",
          "stages",
          "starts",
          "ridge",
          "keep-faces",
          "window-scale",
          "seed",
          "align-window",
          "augment",
          "spoon",
          "local-stages",
          "skip-fold",
          "patch",
          "cell",
          "synthetic",
          "mouth-patch",
          "mouth-scale",
          "tree-levels",
          "trees",
          "tree-depth",
          "tree-pool",
          "tree-starts",
          "tree-oversampling",
          "tree-nu",
          "tree-splits",
          "threads",
          "face-parts",
          "open-shape",
          "refit-open",
          "scan-gates",
          "gate-keep",
          "opening",
          "refit-gates",
          "refit-face",
          "refine",
          "opening-patch",
          "opening-scale",
          "opening-ridge",
          "lip-levels",
          "lip-trees",
          "lip-oversampling",
          "lip-open-weight",
          "opening-open-weight",
          "lip-scale",
          "lip-machine-points",
          "leaf-components",
          "lip-leaf-components",
          "refit-lips",
          "opening-trees",
          "opening-tree-depth",
          "opening-tree-pool",
          "opening-tree-splits",
          "opening-tree-nu",
          "opening-tree-radius",
          "opening-tree-min-leaf",
          "opening-tree-subsample",
          "opening-tree-raise"};
}

}  // namespace

int cmd_train(const Argv& argv) {
  const Args a(argv, train_value_flags(), {"help", "no-mirror"}, {{"-h", "--help"}},
               {"dataset", "negatives"});
  if (a.has("help")) {
    std::cout << kHelp;
    return 0;
  }
  if (!a.positional().empty())
    throw UsageError("train: unexpected argument '" + a.positional()[0] + "'");
  const eval::TrainOptions o = train_options(a);
  const std::string out = *a.get("out");
  check_out_folder(out);
  cv::setNumThreads(1);
  eval::TrainSummary sum;
  const vision::AlignModel m =
      eval::train_alignment(o, sum, [](const std::string& line) { std::cerr << line << "\n"; });
  eval::write_align_model(m, out);
  const auto bytes = m.serialize();
  std::cout << "wrote " << out << " (" << bytes.size() << " bytes): " << sum.faces << " faces, "
            << sum.samples << " crops, " << m.stages.size()
            << " stages, median error after the last "
            << (sum.stage_error.empty() ? 0.0 : sum.stage_error.back())
            << " IOD (training), face score " << sum.face_pos << " / " << sum.face_neg
            << " windows, open score " << sum.open_samples << " mouths (training accuracy "
            << sum.open_train_accuracy << "), opening regressor " << sum.opening_samples
            << " mouths (median error " << sum.opening_train_error << ", training), opening trees "
            << (m.has_opening_trees()
                    ? std::to_string(m.opening_trees.trees()) + " (median error " +
                          std::to_string(sum.opening_tree_error) + ", training)"
                    : std::string("none"))
            << ", lip trees "
            << (m.has_lips() ? std::to_string(m.lips.size()) + " levels (lip error " +
                                   std::to_string(sum.lip_error_before) + " -> " +
                                   std::to_string(sum.lip_error_after) + " IOD, training)"
                             : std::string("none"))
            << ", scan "
            << (m.has_scan_gate() ? std::to_string(m.scan_gate.size()) + " gates"
                                  : std::string("none"))
            << "\n";
  for (const auto& s : sum.skipped) std::cerr << "skipped: " << s << "\n";
  return 0;
}

}  // namespace mealassist::app
