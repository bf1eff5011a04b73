// mealassist evaluate: the detector (both presets) and the peers (OpenCV Haar, dlib HOG + 68
// points) on labelled real faces, cropped like webcam frames; writes a Markdown + HTML report.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <opencv2/core.hpp>
#include <sstream>
#include <tuple>

#include "commands.hpp"
#include "detector_settings.hpp"
#include "mealassist/common/args.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/eval/evaluate.hpp"
#include "mealassist/eval/progress.hpp"
#include "mealassist/eval/report.hpp"
#include "mealassist/io/align_model_file.hpp"

namespace fs = std::filesystem;

namespace mealassist::app {

namespace {

const char* kHelp =
    "usage: mealassist evaluate --dataset DIR [--dataset DIR ...] [options]\n"
    "\n"
    "Runs mealassist's detector and the peers on every annotated face of each folder, each face\n"
    "cropped into a 4:3 window and scaled to 640x480, and writes a report (Markdown + HTML).\n"
    "Formats found by themselves: 300-W .pts (with or without header), dlib imglab XML boxes, the\n"
    "mouth-open CSV. A folder holding only annotated subfolders (like ../shared/data) is split.\n"
    "\n"
    "options:\n"
    "  --dataset DIR        a dataset folder (repeatable)\n"
    "  --preset P           thesis | default | both (default: both)\n"
    "  --report DIR         report folder (default: out/evaluate); it gets report.md, "
    "report.html,\n"
    "                       faces_<folder>.csv, plots/<folder>_*_ced.png and\n"
    "                       gallery/<folder>_<preset>_<k>.jpg. These files of an earlier run are\n"
    "                       removed first; nothing else in the folder is touched\n"
    "  --window-scale S     window width / face width (default: 3.0)\n"
    "  --pad MODE           replicate | black: fill where the window leaves the photo (default: "
    "replicate)\n"
    "  --limit N            at most N >= 1 faces per folder, spread evenly (default: all)\n"
    "  --fold K/N           only the faces of fold K of N (see `mealassist train --skip-fold`)\n"
    "  --model FILE         the default preset's alignment model (default: the built-in one)\n"
    "  --set NAME=VALUE     change one field of each preset's DetectorConfig (repeatable), e.g.\n"
    "                       --set align_face_margin=-0.1 (README: Configuration)\n"
    "  --face-free PATH     a face-free photo or folder of them (repeatable; default: the "
    "documented\n"
    "                       OpenCV sample photos in " MEALASSIST_OPENCV_SAMPLES
    ")\n"
    "  --no-face-free       skip the false-face test\n"
    "  --spoon              draw a spoon and its arm across the lower face of every face with 68\n"
    "                       points (the same on every run; the condition `spoon drawn`)\n"
    "  --no-peers           only mealassist's detector\n"
    "  --haar FILE          Haar cascade (default: " MEALASSIST_HAAR_CASCADE
    ")\n"
    "  --dlib-model FILE    dlib 68-point model (default: " MEALASSIST_DLIB_SHAPE_MODEL
    ")\n"
    "  --gallery N          worst cases drawn per folder and preset (default: 8)\n"
    "\n"
    "Runs single-threaded (cv::setNumThreads(1)) so times compare like for like. Progress goes to\n"
    "stderr: a bar on a terminal, otherwise one line per folder when it is done.\n"
    "The default preset's built-in model was trained on afw_300w, helen_train_300w,\n"
    "helen_mouth_open_fantopop and lfpw_300w_sample_superviseddescent: the report marks its\n"
    "figures on these four folders in-sample. Held-out figures: --fold K/N with a --model from\n"
    "`mealassist train --skip-fold K/N` (scripts/evaluate_folds.sh).\n";

std::vector<fs::path> face_free_paths(const Args& a) {
  std::vector<fs::path> out;
  if (a.has("no-face-free")) return out;
  const auto given = a.get_all("face-free");
  if (given.empty()) {
    for (const auto& n : eval::default_face_free_names())
      out.push_back(fs::path(MEALASSIST_OPENCV_SAMPLES) / n);
    return out;
  }
  for (const auto& g : given) {
    std::error_code ec;
    if (fs::is_directory(g, ec)) {
      std::vector<fs::path> files;
      for (const auto& e : fs::directory_iterator(g, ec))
        if (e.is_regular_file(ec)) files.push_back(e.path());
      std::sort(files.begin(), files.end());
      out.insert(out.end(), files.begin(), files.end());
    } else {
      out.emplace_back(g);
    }
  }
  return out;
}

// The run's settings from the options: crops, face limit and fold, the presets and the model,
// the face-free photos, the gallery size and the dataset folders (each checked to exist).
struct EvaluateOptions {
  eval::EvalOptions eval;
  std::shared_ptr<const vision::AlignModel> model;  // --model, else the built-in one
  std::string preset;                               // thesis | default | both
  std::vector<std::string> presets;
  int gallery = 8;
  std::vector<fs::path> dirs;
};

EvaluateOptions evaluate_options(const Args& a) {
  if (!a.positional().empty())
    throw UsageError("unexpected argument '" + a.positional().front() + "'");
  const auto datasets = a.get_all("dataset");
  if (datasets.empty()) throw UsageError("--dataset DIR is required");

  EvaluateOptions o;
  eval::EvalOptions& opt = o.eval;
  opt.crop.window_scale = a.get_double("window-scale", 3.0);
  if (!(opt.crop.window_scale >= 1.0 && opt.crop.window_scale <= 20.0))
    throw UsageError("--window-scale must be within 1 .. 20, got " + a.get_or("window-scale", ""));
  const std::string pad = a.get_or("pad", "replicate");
  if (pad != "replicate" && pad != "black")
    throw UsageError("--pad must be replicate or black, got '" + pad + "'");
  opt.crop.pad_black = pad == "black";
  opt.limit = a.get_int("limit", 0);
  opt.spoon = a.has("spoon");
  if (const auto f = a.get("fold")) std::tie(opt.fold, opt.folds) = eval::parse_fold(*f, "--fold");
  if (const auto mf = a.get("model"))
    o.model = std::make_shared<const vision::AlignModel>(io::read_align_model(*mf));
  if (a.get("limit") && opt.limit < 1)  // 0 would mean "no face"; leaving --limit out means all
    throw UsageError("--limit must be at least 1, got " + a.get_or("limit", "") +
                     " (leave --limit out to take every face)");
  o.gallery = a.get_int("gallery", 8);
  if (o.gallery < 0 || o.gallery > 100) throw UsageError("--gallery must be within 0 .. 100");
  o.preset = a.get_or("preset", "both");
  if (o.preset == "both")
    o.presets = {"thesis", "default"};
  else if (o.preset == "thesis" || o.preset == "default")
    o.presets = {o.preset};
  else
    throw UsageError("--preset must be thesis, default or both, got '" + o.preset + "'");
  if (o.model && o.preset == "thesis")
    throw UsageError(
        "--model is the default preset's alignment model; --preset thesis does not use it");
  opt.face_free = face_free_paths(a);

  for (const auto& d : datasets) {
    std::error_code ec;
    if (!fs::is_directory(d, ec)) throw IoError("dataset '" + d + "' is not a readable folder");
    o.dirs.emplace_back(d);
  }
  return o;
}

// The methods to run: each preset (with --model and --set), then the peers unless --no-peers.
struct Methods {
  std::vector<std::unique_ptr<eval::Method>> methods;
  std::vector<bool> is_vision;
  std::vector<std::string> in_sample;  // the presets running the built-in model
};

Methods make_methods(const Args& a, const EvaluateOptions& o) {
  Methods ms;
  for (const auto& p : o.presets) {
    vision::DetectorConfig c = vision::DetectorConfig::preset(p);
    if (o.model) c.align_model = o.model;
    const std::vector<std::string> settings = a.get_all("set");
    apply_settings(settings, p, c, /*refuse_unused=*/o.preset != "both");
    // A preset with fields changed is not the preset: its rows say so (the settings are in
    // the command line the report quotes).
    const std::string name = settings.empty() ? p : p + "+set";
    if (c.learned_alignment && !o.model) ms.in_sample.push_back(name);
    ms.methods.push_back(eval::make_vision_method(name, std::move(c)));
    ms.is_vision.push_back(true);
  }
  if (!a.has("no-peers")) {
    ms.methods.push_back(eval::make_haar_method(a.get_or("haar", MEALASSIST_HAAR_CASCADE)));
    ms.methods.push_back(
        eval::make_dlib_method(a.get_or("dlib-model", MEALASSIST_DLIB_SHAPE_MODEL)));
    ms.is_vision.push_back(false);
    ms.is_vision.push_back(false);
  }
  return ms;
}

// Checks that the report folder can be written, before the long run (IoError if not).
void check_report_folder(const fs::path& report_dir) {
  std::error_code ec;
  fs::create_directories(report_dir, ec);
  const fs::path probe = report_dir / ".mealassist_write_test";
  std::ofstream(probe) << "x";
  if (!fs::exists(probe, ec))
    throw IoError("cannot write the report folder '" + report_dir.string() + "'");
  fs::remove(probe, ec);
}

// Every file, face and face-free photo left out, with the reason, on stderr.
void print_skipped(const eval::EvalRun& run) {
  for (const auto& f : run.folders) {
    for (const auto& s : f.dataset.skipped)
      std::cerr << "mealassist evaluate: skipped " << (f.dataset.root / s.file).string() << ": "
                << s.reason << "\n";
    for (const auto& s : f.unreadable)
      std::cerr << "mealassist evaluate: skipped " << (f.dataset.root / s.file).string() << ": "
                << s.reason << "\n";
    for (const auto& s : f.bad_faces)
      std::cerr << "mealassist evaluate: skipped face " << s.file << " in "
                << f.dataset.root.string() << ": " << s.reason << "\n";
    if (f.dataset.faces.empty())
      std::cerr << "mealassist evaluate: no annotated faces in " << f.dataset.root.string() << "\n";
  }
  for (const auto& s : run.face_free_problems)
    std::cerr << "mealassist evaluate: face-free photo " << s.file << ": " << s.reason << "\n";
}

}  // namespace

int cmd_evaluate(const Argv& argv) {
  const Args a(argv,
               {"dataset", "preset", "report", "window-scale", "pad", "limit", "face-free", "haar",
                "dlib-model", "gallery", "model", "fold", "set"},
               {"help", "no-face-free", "no-peers", "spoon"}, {{"-h", "--help"}},
               {"dataset", "face-free", "set"});
  if (a.has("help")) {
    std::cout << kHelp;
    return 0;
  }
  const EvaluateOptions o = evaluate_options(a);

  cv::setNumThreads(1);
  Methods ms = make_methods(a, o);
  const fs::path report_dir = a.get_or("report", "out/evaluate");
  check_report_folder(report_dir);
  eval::ProgressBar bar(std::cerr, eval::stderr_is_tty());
  const eval::EvalRun run = eval::run_evaluation(
      o.dirs, o.eval, ms.methods, ms.is_vision,
      [&](const std::string& s, int done, int total) { bar.update(s, done, total); });
  bar.finish();
  print_skipped(run);

  eval::ReportOptions ro;
  ro.dir = report_dir;
  ro.gallery_per_method = o.gallery;
  ro.in_sample_methods = ms.in_sample;
  std::ostringstream cmd;
  cmd << "mealassist evaluate";
  for (const auto& x : argv) cmd << ' ' << x;
  ro.command = cmd.str();
  eval::write_report(run, ro);

  std::cout << eval::summary_text(run);
  std::cout << "report: " << (report_dir / "report.md").string() << " and report.html ("
            << eval::format_seconds(run.seconds) << ")\n";
  int evaluated = 0;
  for (const auto& f : run.folders) evaluated += static_cast<int>(f.faces.size());
  if (evaluated == 0) {
    std::cerr << "mealassist evaluate: no face could be evaluated\n";
    return 1;
  }
  return 0;
}

}  // namespace mealassist::app
