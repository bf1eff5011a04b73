// Speed of the thesis's detector, step by step and whole, on 640 x 480 frames (drawn faces,
// plus a few real AFW faces cropped webcam-like when ../shared/data exists), against OpenCV's
// Haar cascade and dlib's HOG detector + 68-point shape predictor on the same frames, one
// thread. After the runs it prints a summary with the ratios (of CPU time per frame).
//
//   build/mealassist_bench_vision --benchmark_min_time=0.05
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <span>
#include <string>
#include <vector>

#include "mealassist/io/align_model_file.hpp"
#include "mealassist/io/image_file.hpp"
#include "mealassist/io/synthetic_face.hpp"
#include "mealassist/peers/peers.hpp"
#include "mealassist/vision/align.hpp"
#include "mealassist/vision/detector.hpp"
#include "vision/steps.hpp"

namespace {

namespace fs = std::filesystem;
using namespace mealassist;
using namespace mealassist::vision;
using namespace mealassist::vision::detail;

struct Frame {
  std::string name;
  cv::Mat bgr;
};

std::vector<Frame> synthetic_frames() {
  std::vector<Frame> v;
  io::SyntheticFaceParams p;
  p.mouth_open = 1.0;
  v.push_back({"synthetic_open", io::render_synthetic_face(p).bgr});
  p.mouth_open = 0.0;
  p.tilt_deg = -20.0;
  v.push_back({"synthetic_closed_tilt", io::render_synthetic_face(p).bgr});
  p.mouth_open = 0.6;
  p.tilt_deg = 10.0;
  p.draw_hair = true;
  p.face_width_px = 260.0;
  v.push_back({"synthetic_hair_near", io::render_synthetic_face(p).bgr});
  return v;
}

/// Up to n AFW faces (sorted by name), each cropped to a 4:3 window three face widths wide
/// around its 68 annotated points and scaled to 640 x 480 (the use case's framing).
std::vector<Frame> real_frames(std::size_t n) {
  std::vector<Frame> v;
  const fs::path dir = fs::path(MEALASSIST_SHARED_DATA) / "afw_300w" / "images_and_pts";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return v;
  std::vector<fs::path> pts;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.path().extension() == ".pts") pts.push_back(e.path());
  std::sort(pts.begin(), pts.end());
  for (const fs::path& p : pts) {
    if (v.size() >= n) break;
    std::ifstream in(p);
    float xmin = 1e9f, ymin = 1e9f, xmax = -1e9f, ymax = -1e9f, x, y;
    int k = 0;
    while (in >> x >> y) {
      xmin = std::min(xmin, x - 1);
      xmax = std::max(xmax, x - 1);
      ymin = std::min(ymin, y - 1);
      ymax = std::max(ymax, y - 1);
      ++k;
    }
    if (k != 68) continue;
    const cv::Mat img = cv::imread(fs::path(p).replace_extension(".jpg").string());
    if (img.empty()) continue;
    const double fw = std::max(xmax - xmin, 0.75f * (ymax - ymin));
    if (fw < 80) continue;  // too small to be a webcam face once enlarged
    const double ww = 3.0 * fw, s = 640.0 / ww;
    const double cx = (xmin + xmax) / 2.0, cy = (ymin + ymax) / 2.0;
    const cv::Matx23d m(s, 0, 320 - cx * s, 0, s, 240 - cy * s);
    cv::Mat out;
    cv::warpAffine(img, out, m, cv::Size(640, 480), s < 1 ? cv::INTER_AREA : cv::INTER_LINEAR,
                   cv::BORDER_REPLICATE);
    v.push_back({"afw_" + p.stem().string(), out});
  }
  return v;
}

std::vector<Frame>& frames() {
  static std::vector<Frame> f = [] {
    auto v = synthetic_frames();
    for (auto& r : real_frames(3)) v.push_back(std::move(r));
    return v;
  }();
  return f;
}

// ---- the detector's steps on the first synthetic frame ------------------------------------

struct StepFixture {
  RgbView view;
  DetectionResult r;
  CompiledSkin skin{DetectorConfig::defaults().skin};
  std::vector<std::uint8_t> grid, smooth, mask, dark, mouth;
  std::vector<std::int32_t> labels, stack;
  std::vector<float> raw, profile;
  RunLabeler labeler;
  StepFixture() {
    view = io::view_of(frames()[0].bgr);
    Detector d;
    r = d.detect(view);
    grid.resize(1200);
    smooth.resize(1200);
    labels.resize(1200);
    stack.resize(1200);
    mask.resize(640 * 480);
    dark.resize(640 * 480);
    mouth.resize(640 * 640);
    raw.resize(480);
    profile.resize(480);
    mosaic_skin(view, skin, 16, 40, 30, grid);
    smooth3x3(grid, 40, 30, 1, smooth);
    skin_pass(view, skin, r.coarse_face, mask);
    dark_mask(view, r.face, r.dark_threshold, dark);
    labeler.label(dark, r.face.width, r.face.height);
  }
};
StepFixture& fx() {
  static StepFixture f;
  return f;
}

void BM_Step1_MosaicSkin(benchmark::State& st) {
  auto& f = fx();
  for (auto _ : st) benchmark::DoNotOptimize(mosaic_skin(f.view, f.skin, 16, 40, 30, f.grid));
}
void BM_Step2_Smooth3x3(benchmark::State& st) {
  auto& f = fx();
  for (auto _ : st) {
    smooth3x3(f.grid, 40, 30, 1, f.smooth);
    benchmark::ClobberMemory();
  }
}
void BM_Step3_LargestComponent(benchmark::State& st) {
  auto& f = fx();
  for (auto _ : st)
    benchmark::DoNotOptimize(largest_component(f.smooth, 40, 30, f.labels, f.stack));
}
void BM_Step4_SkinPass(benchmark::State& st) {
  auto& f = fx();
  for (auto _ : st) benchmark::DoNotOptimize(skin_pass(f.view, f.skin, f.r.coarse_face, f.mask));
  st.counters["pixels"] = f.r.coarse_face.area();
}
void BM_Step4_SkinPassAtSimdLevel(benchmark::State& st) {
  // The same second pass with the kernels capped: 0 portable C++, 1 AVX2, 2 AVX-512BW.
  auto& f = fx();
  const int used = limit_simd(static_cast<int>(st.range(0)));
  for (auto _ : st) benchmark::DoNotOptimize(skin_pass(f.view, f.skin, f.r.coarse_face, f.mask));
  limit_simd(2);
  st.SetLabel("level " + std::to_string(used));
}
void BM_Step5_SkinMedianAndRowProfile(benchmark::State& st) {
  auto& f = fx();
  const int n = std::max(1, static_cast<int>(std::lround(f.r.face.height / 80.0)));
  for (auto _ : st) {
    benchmark::DoNotOptimize(skin_median_r(f.view, f.r.coarse_face, f.mask, 4));
    row_profile(f.view, f.skin, f.r.face, f.r.coarse_face, f.mask, n, f.raw, f.profile);
    benchmark::ClobberMemory();
  }
}
void BM_Step6a_DarkMask(benchmark::State& st) {
  auto& f = fx();
  for (auto _ : st) {
    dark_mask(f.view, f.r.face, f.r.dark_threshold, f.dark);
    benchmark::ClobberMemory();
  }
  st.counters["pixels"] = f.r.face.area();
}
void BM_Step6b_LabelNostrilRegion(benchmark::State& st) {
  auto& f = fx();
  for (auto _ : st) {
    f.labeler.label(f.dark, f.r.face.width, f.r.face.height);
    benchmark::DoNotOptimize(f.labeler.blobs().size());
  }
}
void BM_Step6c_FilterAndPair(benchmark::State& st) {
  auto& f = fx();
  std::array<NostrilCandidate, kMaxNostrilCandidates> c{};
  PairRules rules;
  rules.slope_max = 0.7;
  for (auto _ : st) {
    int dropped = 0;
    const int n = filter_nostril_candidates(f.labeler.blobs(), f.r.face, true, 10, 200, 1.0 / 3,
                                            3.0, c, &dropped);
    PairChoice pc;
    benchmark::DoNotOptimize(choose_nostril_pair(
        std::span<const NostrilCandidate>(c.data(), static_cast<std::size_t>(n)),
        std::span<const float>(f.profile.data(), static_cast<std::size_t>(f.r.face.height)),
        f.r.face, rules, pc));
  }
}
void BM_Step7_MouthSampleAndLabel(benchmark::State& st) {
  auto& f = fx();
  const int cols = static_cast<int>(std::lround(f.r.mouth_search.width_px));
  const int rows = static_cast<int>(std::lround(f.r.mouth_search.height_px));
  RunLabeler lab;
  for (auto _ : st) {
    sample_dark_rotated(f.view, f.r.mouth_search, f.r.dark_threshold, cols, rows, f.mouth);
    lab.label(f.mouth, cols, rows);
    benchmark::DoNotOptimize(lab.blobs().size());
  }
}
void BM_OpenCV_ConnectedComponents_FullFrame(benchmark::State& st) {
  // What labelling the whole frame would cost (the thesis labels only inside small regions).
  cv::Mat r, bin, labels, stats, cents;
  cv::extractChannel(frames()[0].bgr, r, 2);
  cv::threshold(r, bin, 83, 1, cv::THRESH_BINARY_INV);
  for (auto _ : st)
    benchmark::DoNotOptimize(
        cv::connectedComponentsWithStats(bin, labels, stats, cents, 8, CV_32S));
}

// ---- whole detections and peers, per frame ------------------------------------------------

// The preset; with MEALASSIST_BENCH_MODEL=FILE (a `mealassist train` model) the default preset
// uses that model instead of the built-in one (to time a candidate before it is shipped).
DetectorConfig bench_config(const char* preset) {
  DetectorConfig c = DetectorConfig::preset(preset);
  static const std::shared_ptr<const AlignModel> model = []() -> std::shared_ptr<const AlignModel> {
    const char* f = std::getenv("MEALASSIST_BENCH_MODEL");
    if (!f || !*f) return nullptr;
    return std::make_shared<const AlignModel>(mealassist::io::read_align_model(f));
  }();
  if (model && c.learned_alignment) c.align_model = model;
  return c;
}

// ---- the learned alignment's parts on a tracked frame ---------------------------------------

// Each part a tracked frame runs, alone, on the first frame's found face (the default preset's
// model): the last global stage, the 68-point trees, the face score, the lip trees and the
// mouth reading (open score and opening regressor).
void register_align_parts() {
  static const cv::Mat img = frames().back().bgr;
  static const DetectorConfig c = bench_config("default");
  const AlignModel* m = c.align_model ? c.align_model.get() : &AlignModel::builtin();
  static Shape68 found{};
  {
    Detector d(c);
    const DetectionResult r = d.detect(io::view_of(img));
    if (!r.shape_found) return;
    found = to_align_frame(r.shape);
  }
  using Part = double (*)(const RgbView&, const AlignModel&, AlignScratch&, Shape68&);
  const std::pair<const char*, Part> parts[] = {
      {"global_stage",
       [](const RgbView& v, const AlignModel& am, AlignScratch& s, Shape68& sh) {
         const std::size_t g = am.global_stages();
         return g > 0 && align_from(v, am, g - 1, 1, s, sh) ? 1.0 : 0.0;
       }},
      {"trees68", [](const RgbView& v, const AlignModel& am, AlignScratch& s,
                     Shape68& sh) { return ert_from_window(v, am, s, sh) ? 1.0 : 0.0; }},
      {"face_score", [](const RgbView& v, const AlignModel& am, AlignScratch& s,
                        Shape68& sh) { return face_score(v, am, sh, s); }},
      {"lip_trees", [](const RgbView& v, const AlignModel& am, AlignScratch& s,
                       Shape68& sh) { return lip_fit(v, am, s, sh) ? 1.0 : 0.0; }},
      {"mouth_reading", [](const RgbView& v, const AlignModel& am, AlignScratch& s,
                           Shape68& sh) { return mouth_reading(v, am, sh, s).opening; }},
  };
  for (const auto& [name, part] : parts)
    benchmark::RegisterBenchmark(("align_parts/" + std::string(name)).c_str(),
                                 [m, part = part](benchmark::State& st) {
                                   AlignScratch s;
                                   s.reserve(*m);
                                   const RgbView v = io::view_of(img);
                                   for (auto _ : st) {
                                     Shape68 sh = found;
                                     benchmark::DoNotOptimize(part(v, *m, s, sh));
                                   }
                                 })
        ->Unit(benchmark::kMicrosecond);
}

void register_all() {
  benchmark::RegisterBenchmark("step1_mosaic_skin", BM_Step1_MosaicSkin);
  benchmark::RegisterBenchmark("step2_smooth3x3", BM_Step2_Smooth3x3);
  benchmark::RegisterBenchmark("step3_largest_component", BM_Step3_LargestComponent);
  benchmark::RegisterBenchmark("step4_skin_pass", BM_Step4_SkinPass);
  benchmark::RegisterBenchmark("step4_skin_pass_simd", BM_Step4_SkinPassAtSimdLevel)
      ->DenseRange(0, 2);
  benchmark::RegisterBenchmark("step5_median_row_profile", BM_Step5_SkinMedianAndRowProfile);
  benchmark::RegisterBenchmark("step6a_dark_mask", BM_Step6a_DarkMask);
  benchmark::RegisterBenchmark("step6b_label_nostril_region", BM_Step6b_LabelNostrilRegion);
  benchmark::RegisterBenchmark("step6c_filter_and_pair", BM_Step6c_FilterAndPair);
  benchmark::RegisterBenchmark("step7_mouth_sample_label", BM_Step7_MouthSampleAndLabel);
  benchmark::RegisterBenchmark("opencv_connected_components_full_frame",
                               BM_OpenCV_ConnectedComponents_FullFrame)
      ->Unit(benchmark::kMicrosecond);
  register_align_parts();

  for (const Frame& fr : frames()) {
    const cv::Mat* img = &fr.bgr;
    for (const char* preset : {"thesis", "default"}) {
      benchmark::RegisterBenchmark(("detect/" + std::string(preset) + "/" + fr.name).c_str(),
                                   [img, preset](benchmark::State& st) {
                                     Detector d(bench_config(preset));
                                     const RgbView v = io::view_of(*img);
                                     d.detect(v);
                                     for (auto _ : st) benchmark::DoNotOptimize(d.detect(v).reason);
                                     st.SetLabel(std::string(to_string(d.detect(v).reason)));
                                   })
          ->Unit(benchmark::kMicrosecond);
    }
    // The same frame again in a stream (Detector::detect with a FaceTrack): the previous
    // frame's points start the trees, no mosaic or search when the face score passes.
    benchmark::RegisterBenchmark(("tracked/default/" + fr.name).c_str(), [img](
                                                                             benchmark::State& st) {
      Detector d(bench_config("default"));
      const RgbView v = io::view_of(*img);
      DetectionResult r;
      d.detect(v, r);
      const vision::FaceTrack t = vision::next_track(r, vision::FaceTrack{});
      for (auto _ : st) {
        d.detect(v, t, r);
        benchmark::DoNotOptimize(r.reason);
      }
      st.SetLabel(std::string(to_string(r.reason)) + (r.tracked ? ", tracked" : ", searched"));
    })->Unit(benchmark::kMicrosecond);
    // The same frame as a stream keeps it (the track follows each frame's own points, as
    // `mealassist run` keeps it): the points, and so the trees' leaves, change from frame to
    // frame, where tracked/* reads the same leaves, from the cache, every time.
    benchmark::RegisterBenchmark(("tracked_stream/default/" + fr.name).c_str(),
                                 [img](benchmark::State& st) {
                                   Detector d(bench_config("default"));
                                   const RgbView v = io::view_of(*img);
                                   DetectionResult r;
                                   vision::FaceTrack t;
                                   std::size_t tracked = 0, n = 0;
                                   for (auto _ : st) {
                                     d.detect(v, t, r);
                                     t = vision::next_track(r, t);
                                     tracked += r.tracked ? 1 : 0;
                                     ++n;
                                   }
                                   st.counters["tracked_share"] =
                                       n ? static_cast<double>(tracked) / static_cast<double>(n)
                                         : 0.0;
                                 })
        ->Unit(benchmark::kMicrosecond);
  }
  // Frames without a face (the default preset then tries every retry start on the skin
  // component): three OpenCV sample photos scaled to 640 x 480. Not in the 6-frame mean.
  for (const char* name : {"fruits.jpg", "building.jpg", "baboon.jpg"}) {
    const fs::path p = fs::path(MEALASSIST_OPENCV_SAMPLES) / name;
    cv::Mat img = cv::imread(p.string(), cv::IMREAD_COLOR);
    if (img.empty()) continue;
    static std::vector<cv::Mat> keep(8);
    static std::size_t used = 0;
    cv::resize(img, keep[used], cv::Size(640, 480), 0, 0, cv::INTER_AREA);
    const cv::Mat* m = &keep[used++];
    // ... and with the scan gates on (DetectorConfig::align_search_gate, off by default).
    for (const bool gated : {false, true})
      benchmark::RegisterBenchmark(((gated ? "face_free/default+gates/" : "face_free/default/") +
                                    fs::path(name).stem().string())
                                       .c_str(),
                                   [m, gated](benchmark::State& st) {
                                     DetectorConfig c = bench_config("default");
                                     c.align_search_gate = gated;
                                     Detector d(c);
                                     const RgbView v = io::view_of(*m);
                                     d.detect(v);
                                     for (auto _ : st) benchmark::DoNotOptimize(d.detect(v).reason);
                                     st.SetLabel(std::string(to_string(d.detect(v).reason)) + ", " +
                                                 std::to_string(d.detect(v).search_gated) + " of " +
                                                 std::to_string(d.detect(v).search_windows) +
                                                 " scan windows gated");
                                   })
          ->Unit(benchmark::kMicrosecond);
    // ... and in a stream with nobody seated for a while (more than track_slice_after frames
    // without a face, the steady state of a robot waiting for a person): a slice of the scan
    // per frame (the mean over the slices).
    benchmark::RegisterBenchmark(
        ("face_free/default+stream/" + fs::path(name).stem().string()).c_str(),
        [m](benchmark::State& st) {
          const DetectorConfig c = bench_config("default");
          Detector d(c);
          const RgbView v = io::view_of(*m);
          DetectionResult r;
          vision::FaceTrack t;
          t.frames_without_face = c.track_slice_after + 1;
          for (auto _ : st) {
            d.detect(v, t, r);
            t = vision::next_track(r, t);
          }
          st.SetLabel(std::string(to_string(r.reason)) + ", 1 of " + std::to_string(r.scan_slices) +
                      " scan slices a frame");
        })
        ->Unit(benchmark::kMicrosecond);
  }
  const bool have_haar = fs::exists(MEALASSIST_HAAR_CASCADE);
  const bool have_dlib = fs::exists(MEALASSIST_DLIB_SHAPE_MODEL);
  for (const Frame& fr : frames()) {
    const cv::Mat* img = &fr.bgr;
    if (have_haar)
      benchmark::RegisterBenchmark(("haar/" + fr.name).c_str(), [img](benchmark::State& st) {
        static peers::HaarFaceDetector haar(MEALASSIST_HAAR_CASCADE);
        std::size_t n = 0;
        for (auto _ : st) n = haar.detect(*img).size();
        st.SetLabel(std::to_string(n) + " faces");
      })->Unit(benchmark::kMillisecond);
    if (have_dlib) {
      benchmark::RegisterBenchmark(("dlib_hog/" + fr.name).c_str(), [img](benchmark::State& st) {
        static peers::DlibFaceLandmarker dlib(MEALASSIST_DLIB_SHAPE_MODEL);
        std::size_t n = 0;
        for (auto _ : st) n = dlib.detect_boxes(*img).size();
        st.SetLabel(std::to_string(n) + " faces");
      })->Unit(benchmark::kMillisecond);
      benchmark::RegisterBenchmark(
          ("dlib_hog_landmarks/" + fr.name).c_str(),
          [img](benchmark::State& st) {
            static peers::DlibFaceLandmarker dlib(MEALASSIST_DLIB_SHAPE_MODEL);
            std::size_t n = 0;
            for (auto _ : st) n = dlib.detect(*img).size();
            st.SetLabel(std::to_string(n) + " faces");
          })
          ->Unit(benchmark::kMillisecond);
    }
  }
}

/// Console output as usual, and every run's real time per iteration kept for the summary.
class Recorder : public benchmark::ConsoleReporter {
 public:
  std::map<std::string, double> ms;       // name -> CPU ms per iteration (this thread's core time)
  std::map<std::string, double> real_ms;  // name -> wall-clock ms per iteration
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs)
      if (!r.error_occurred && r.run_type == Run::RT_Iteration) {
        const double to_ms = 1e3 / benchmark::GetTimeUnitMultiplier(r.time_unit);
        ms[r.benchmark_name()] = r.GetAdjustedCPUTime() * to_ms;
        real_ms[r.benchmark_name()] = r.GetAdjustedRealTime() * to_ms;
      }
    ConsoleReporter::ReportRuns(runs);
  }
};

double mean_of(const std::map<std::string, double>& ms, const std::string& prefix, int* n) {
  double sum = 0.0;
  *n = 0;
  for (const auto& [k, v] : ms)
    if (k.rfind(prefix, 0) == 0) {
      sum += v;
      ++*n;
    }
  return *n ? sum / *n : 0.0;
}

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // one core, as the targets say
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  register_all();
  Recorder rec;
  benchmark::RunSpecifiedBenchmarks(&rec);

  std::printf("\nSummary (mean CPU time per 640x480 frame over %zu frames", frames().size());
  int nreal = 0;
  for (const auto& f : frames()) nreal += f.name.rfind("afw_", 0) == 0;
  std::printf(
      ", %d of them real AFW crops; one thread; CPU time, not wall\n"
      "clock, because other jobs share the cores: wall / CPU here = %.2f):\n",
      nreal, [&] {
        int k = 0;
        const double c = mean_of(rec.ms, "detect/", &k);
        const double w = mean_of(rec.real_ms, "detect/", &k);
        return c > 0 ? w / c : 0.0;
      }());
  int n = 0;
  const double thesis = mean_of(rec.ms, "detect/thesis/", &n);
  const double def = mean_of(rec.ms, "detect/default/", &n);
  int nh = 0, nd = 0, nl = 0;
  const double haar = mean_of(rec.ms, "haar/", &nh);
  const double hog = mean_of(rec.ms, "dlib_hog/", &nd);
  const double hogl = mean_of(rec.ms, "dlib_hog_landmarks/", &nl);
  int ns = 0, nsyn = 0;
  const double def_syn = mean_of(rec.ms, "detect/default/synthetic", &nsyn);
  const double thesis_syn = mean_of(rec.ms, "detect/thesis/synthetic", &ns);
  if (n) {
    std::printf("  mealassist detect, thesis preset : %9.4f ms (synthetic faces only: %.4f ms)\n",
                thesis, thesis_syn);
    std::printf("  mealassist detect, default preset: %9.4f ms (synthetic faces only: %.4f ms)\n",
                def, def_syn);
    std::printf("  target: whole detection <= 0.25 ms: %s\n",
                std::max(thesis, def) <= 0.25 ? "met" : "NOT met");
    double worst_free = 0;
    for (const auto& [name, t] : rec.ms)
      if (name.rfind("face_free/default/", 0) == 0) worst_free = std::max(worst_free, t);
    if (worst_free > 0)
      std::printf("  default preset on face-free photos: up to %.4f ms (%s 0.25 ms)\n", worst_free,
                  worst_free <= 0.25 ? "within" : "over");
  }
  if (nh)
    std::printf("  OpenCV Haar (1.1, 3, 60x60)      : %9.3f ms  = %6.0fx the default preset\n",
                haar, haar / def);
  if (nd) std::printf("  dlib HOG boxes                   : %9.3f ms  = %6.0fx\n", hog, hog / def);
  if (nl) {
    std::printf("  dlib HOG + 68 landmarks          : %9.3f ms  = %6.0fx  (target >= 100x: %s)\n",
                hogl, hogl / def, hogl / def >= 100 ? "met" : "NOT met");
    std::printf("                                     thesis preset: %6.0fx\n", hogl / thesis);
  }
  if (!nh || !nl) std::printf("  (peer models missing: install opencv-data and libdlib-data)\n");
  benchmark::Shutdown();
  return 0;
}
