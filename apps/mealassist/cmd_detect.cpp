// mealassist detect: the thesis's face / nostril / mouth detector on image files or on the
// built-in synthetic face; annotated images and one JSON record per image.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <new>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "detector_settings.hpp"
#include "mealassist/common/args.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/io/align_model_file.hpp"
#include "mealassist/io/image_file.hpp"
#include "mealassist/io/synthetic_face.hpp"
#include "mealassist/vision/align.hpp"
#include "mealassist/vision/detector.hpp"
#include "version.hpp"

namespace mealassist::app {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using vision::DetectionResult;

constexpr const char* kUsage =
    "usage: mealassist detect IMAGE... [--out DIR] [--json] [--preset thesis|default] [--set "
    "N=V]...\n"
    "       mealassist detect --sample [--mouth-open X] [--out DIR] [--json] [--preset P]\n"
    "\n"
    "Finds the face, the nostrils and the mouth (thesis chapter 3) in each colour image, and\n"
    "writes DIR/<name>_detect.png (annotated) and DIR/<name>.json. --sample renders the\n"
    "built-in synthetic face (mouth opening X in 0..1, default 1) instead of reading files.\n"
    "  --out DIR      output folder, created if needed (default out/detect)\n"
    "  --json         print one JSON record per image on stdout instead of a short line\n"
    "  --preset P     thesis (the thesis's numbers) or default (recommended; see README)\n"
    "  --model FILE   the default preset's alignment model (from `mealassist train`; default:\n"
    "                 the one built in)\n"
    "  --set NAME=VALUE  change one field of the preset's DetectorConfig (repeatable), e.g.\n"
    "                 --set align_face_margin=-0.1 --set skin.r_max=170 (README: Configuration)\n"
    "The annotated image draws the detector's steps (legend along its bottom); with the default\n"
    "preset also the 68 points as dots and the face and open scores. Images wider than 1280 px\n"
    "are annotated scaled down to 1280 px wide (the record's annotated_scale; 1: not scaled).\n"
    "Images of more than 40 megapixels are refused before decoding (environment variable\n"
    "MEALASSIST_MAX_IMAGE_PIXELS changes the limit; docs/reliability.md lists every limit).\n"
    "Exit code 0 when every image was read and processed, 1 when one could not be read, is\n"
    "too small for the detector or ran out of memory (the others are still processed), 2 for\n"
    "bad usage.\n";

json point(const vision::PointF& p) { return json::array({p.x, p.y}); }
json rect(const vision::RectI& r) {
  return json{{"x", r.x}, {"y", r.y}, {"width", r.width}, {"height", r.height}};
}

/// The record of one result. `learned`: the learned alignment finds the features (the default
/// preset), so the dark-blob steps' fields it never fills (skin pixels and their median R, the
/// nostril threshold, the nostril candidates, the pair's indices among them and its score, the
/// mouth's dark area) are left out instead of reported as 0, [] and [-1, -1].
json to_json(const DetectionResult& r, bool learned) {
  json j;
  j["reason"] = std::string(vision::to_string(r.reason));
  j["mosaic"] = {{"block_px", r.block_px},
                 {"cols", r.grid_cols},
                 {"rows", r.grid_rows},
                 {"skin_blocks", r.skin_blocks},
                 {"face_blocks", r.face_blocks}};
  json face{{"found", r.face_found}};
  if (r.face_found) {
    face["coarse"] = rect(r.coarse_face);
    face["coarse_centroid"] = point(r.coarse_centroid);
    face["final"] = rect(r.face);
    face["centroid"] = point(r.face_centroid);
    if (!learned || r.face_skin_px > 0) face["skin_px"] = r.face_skin_px;
    if (!learned || r.skin_median_r > 0) face["skin_median_r"] = r.skin_median_r;
  }
  j["face"] = face;
  json nos{{"found", r.nostrils_found}};
  if (!learned || r.dark_threshold > 0) nos["dark_threshold"] = r.dark_threshold;
  if (!learned || r.candidate_count > 0 || r.candidates_dropped > 0) {
    json cands = json::array();
    for (int i = 0; i < r.candidate_count; ++i) {
      const auto& c = r.candidates[static_cast<std::size_t>(i)];
      cands.push_back({{"centroid", point(c.centroid)},
                       {"box", rect(c.box)},
                       {"area_px", c.area_px},
                       {"aspect", c.aspect}});
    }
    nos["candidates"] = cands;
    nos["candidates_dropped"] = r.candidates_dropped;
  }
  if (r.nostrils_found) {
    if (!learned || r.pair_first >= 0) nos["pair"] = json::array({r.pair_first, r.pair_second});
    nos["left"] = point(r.nostril_left);
    nos["right"] = point(r.nostril_right);
    nos["centre"] = point(r.nostril_centre);
    if (!learned || r.pair_score != 0.0) nos["score"] = r.pair_score;
    nos["slope"] = r.pair_slope;
    nos["distance_px"] = r.pair_distance_px;
  }
  j["nostrils"] = nos;
  json mouth{{"searched", r.mouth_searched}, {"found", r.mouth_found}, {"open", r.mouth_open}};
  if (r.mouth_searched) {
    mouth["search"] = {{"centre", point(r.mouth_search.centre)},
                       {"width_px", r.mouth_search.width_px},
                       {"height_px", r.mouth_search.height_px},
                       {"angle_deg", r.mouth_search.angle_rad * 180.0 / M_PI}};
    mouth["h_nose_px"] = r.h_nose_px;
  }
  if (r.mouth_found) {
    mouth["box"] = rect(r.mouth_box);
    mouth["centre"] = point(r.mouth_centre);
    if (!learned || r.mouth_area_px > 0) {  // the thesis's dark-area rule (align_open_rule)
      mouth["area_px"] = r.mouth_area_px;
      mouth["area_norm"] = r.mouth_area_norm;
    }
  }
  j["mouth"] = mouth;
  j["head_down"] = r.head_down;
  if (r.shape_found) {  // the default preset's learned alignment
    json pts = json::array();
    for (const auto& p : r.shape) pts.push_back(point(p));
    j["alignment"] = {
        {"points68", pts}, {"face_score", r.face_score}, {"open_score", r.open_score}};
    if (std::isfinite(r.opening)) j["alignment"]["opening"] = r.opening;
  }
  return j;
}

cv::Point pt(const vision::PointF& p) {
  return {static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y))};
}
cv::Rect cvrect(const vision::RectI& r) { return {r.x, r.y, r.width, r.height}; }

/// Annotated images wider than this are written scaled down to it (a photo's annotation stays
/// a reasonable file); the JSON record's annotated_scale says by how much.
constexpr int kMaxAnnotatedWidth = 1280;
/// The colour of the learned alignment's 68 points (BGR magenta).
const cv::Scalar kPointColour(255, 0, 255);

void outlined_text(cv::Mat& img, const std::string& text, cv::Point at, double fs, int th,
                   const cv::Scalar& colour) {
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, fs, {0, 0, 0}, th + 2, cv::LINE_AA);
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, fs, colour, th, cv::LINE_AA);
}

/// Draws the result as in the thesis's figures: coarse face rectangle red, final white,
/// nostril candidates yellow, chosen pair green, mouth search rectangle cyan, mouth box
/// green when open and orange when closed, and the state in the corner. With the learned
/// alignment (the default preset) also its 68 points as small magenta dots and its face and
/// open scores under the state; a one-line legend along the bottom.
cv::Mat annotate(const cv::Mat& bgr, const DetectionResult& r) {
  cv::Mat out = bgr.clone();
  const double s = std::max(1.0, bgr.cols / 640.0);
  const int th = std::max(1, static_cast<int>(std::lround(s)));
  if (r.face_found) {
    cv::rectangle(out, cvrect(r.coarse_face), {0, 0, 255}, th);
    cv::rectangle(out, cvrect(r.face), {255, 255, 255}, th);
  }
  for (int i = 0; i < r.candidate_count; ++i)
    cv::circle(out, pt(r.candidates[static_cast<std::size_t>(i)].centroid),
               static_cast<int>(std::lround(3 * s)), {0, 255, 255}, th);
  if (r.nostrils_found) {
    cv::line(out, pt(r.nostril_left), pt(r.nostril_right), {0, 255, 0}, th);
    for (const auto& p : {r.nostril_left, r.nostril_right})
      cv::circle(out, pt(p), static_cast<int>(std::lround(2 * s)), {0, 255, 0}, cv::FILLED);
  }
  if (r.mouth_searched) {
    const cv::RotatedRect rr(cv::Point2f(static_cast<float>(r.mouth_search.centre.x),
                                         static_cast<float>(r.mouth_search.centre.y)),
                             cv::Size2f(static_cast<float>(r.mouth_search.width_px),
                                        static_cast<float>(r.mouth_search.height_px)),
                             static_cast<float>(r.mouth_search.angle_rad * 180.0 / M_PI));
    cv::Point2f c[4];
    rr.points(c);
    for (int i = 0; i < 4; ++i) cv::line(out, c[i], c[(i + 1) % 4], {255, 255, 0}, th);
  }
  if (r.mouth_found) {
    const cv::Scalar col = r.mouth_open ? cv::Scalar(0, 255, 0) : cv::Scalar(0, 140, 255);
    cv::rectangle(out, cvrect(r.mouth_box), col, th);
    cv::drawMarker(out, pt(r.mouth_centre), col, cv::MARKER_CROSS,
                   static_cast<int>(std::lround(8 * s)), th);
  }
  if (r.shape_found) {
    const int radius = std::max(1, static_cast<int>(std::lround(1.5 * s)));
    for (const auto& p : r.shape)
      cv::circle(out, pt(p), radius, kPointColour, cv::FILLED, cv::LINE_8);
  }
  std::string label = r.reason == vision::Reason::ok ? "OPEN"
                      : r.reason == vision::Reason::mouth_closed
                          ? "CLOSED"
                          : std::string(vision::to_string(r.reason));
  const double fs = 0.8 * s;
  outlined_text(out, label, {static_cast<int>(10 * s), static_cast<int>(30 * s)}, fs, th,
                r.reason == vision::Reason::ok ? cv::Scalar(0, 255, 0) : cv::Scalar(0, 200, 255));
  if (r.shape_found) {
    char scores[128];
    std::snprintf(scores, sizeof scores, "face score %.2f  open score %.2f  opening %.2f",
                  r.face_score, r.open_score, r.opening);
    outlined_text(out, scores, {static_cast<int>(10 * s), static_cast<int>(58 * s)}, 0.6 * s, th,
                  {255, 255, 255});
  }
  const std::string legend =
      r.shape_found ? "dots: 68 points  red: coarse face  white: face  green: nostrils  mouth box: "
                      "green open, "
                      "orange closed"
                    : "red: coarse face  white: face  yellow: nostril candidates  green: nostrils  "
                      "cyan: mouth search  mouth box: green open, orange closed";
  // Font scale so the legend fits the width.
  int base = 0;
  const cv::Size one = cv::getTextSize(legend, cv::FONT_HERSHEY_SIMPLEX, 1.0, th, &base);
  const double lfs = std::min(0.45 * s, 0.96 * out.cols / std::max(1, one.width));
  const int lh = static_cast<int>(std::ceil(lfs * (one.height + base))) + 6;
  if (out.rows > 4 * lh) {
    cv::rectangle(out, cv::Rect(0, out.rows - lh, out.cols, lh), {0, 0, 0}, cv::FILLED);
    cv::putText(out, legend,
                {static_cast<int>(0.02 * out.cols), out.rows - 4 - static_cast<int>(lfs * base)},
                cv::FONT_HERSHEY_SIMPLEX, lfs, {255, 255, 255}, std::max(1, th / 2), cv::LINE_AA);
  }
  return out;
}

/// The annotation as written: scaled down to kMaxAnnotatedWidth when wider. `scale`: the
/// written width over the image's.
cv::Mat annotated_for_file(const cv::Mat& annotated, double& scale) {
  scale = 1.0;
  if (annotated.cols <= kMaxAnnotatedWidth) return annotated;
  scale = static_cast<double>(kMaxAnnotatedWidth) / annotated.cols;
  cv::Mat small;
  const int h = std::max(1, static_cast<int>(std::lround(annotated.rows * scale)));
  cv::resize(annotated, small, cv::Size(kMaxAnnotatedWidth, h), 0, 0, cv::INTER_AREA);
  return small;
}

std::string human_line(const std::string& name, const DetectionResult& r) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(1) << name << ": " << vision::to_string(r.reason);
  if (r.face_found)
    os << "  face " << r.face.x << "," << r.face.y << " " << r.face.width << "x" << r.face.height;
  if (r.nostrils_found)
    os << "  nostrils (" << r.nostril_left.x << "," << r.nostril_left.y << ") ("
       << r.nostril_right.x << "," << r.nostril_right.y << ")";
  if (r.mouth_found) {
    os << "  mouth " << (r.mouth_open ? "OPEN" : "CLOSED") << " (" << r.mouth_centre.x << ","
       << r.mouth_centre.y << ")";
    if (r.shape_found)  // learned alignment: the scores, not a dark area
      os << " face score " << std::setprecision(3) << r.face_score << " open score " << r.open_score
         << " opening " << r.opening;
    else
      os << " area " << std::setprecision(4) << r.mouth_area_norm;
  }
  return os.str();
}

/// The detector needs at least this many mosaic blocks across and down (detector.hpp,
/// Reason::bad_input); block side from the result (it depends on the width and the preset).
constexpr int kMinMosaicBlocks = 3;

/// Why the detector refused a loaded image (Reason::bad_input), in words naming the file
/// and the minimum size; empty when it did not refuse it.
std::string refusal(const std::string& name, const cv::Mat& bgr, const DetectionResult& r) {
  if (r.reason != vision::Reason::bad_input) return {};
  std::ostringstream os;
  os << "image '" << name << "' (" << bgr.cols << " x " << bgr.rows << " px) ";
  if (r.block_px > 0 && (r.grid_cols < kMinMosaicBlocks || r.grid_rows < kMinMosaicBlocks)) {
    const int min_px = kMinMosaicBlocks * r.block_px;
    os << "is too small for the detector: at this width the mosaic block is " << r.block_px
       << " px, giving " << r.grid_cols << " x " << r.grid_rows << " blocks; it needs at least "
       << kMinMosaicBlocks << " x " << kMinMosaicBlocks << " blocks, i.e. at least " << min_px
       << " x " << min_px << " px at this width";
  } else {
    os << "was refused by the detector (bad_input)";
  }
  return os.str();
}

/// Now as UTC ISO 8601 with milliseconds: "2026-12-17T14:56:21.042Z".
std::string utc_now() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()) % 1000;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  char out[40];
  std::snprintf(out, sizeof out, "%s.%03dZ", buf, static_cast<int>(ms.count()));
  return out;
}

std::string unique_stem(const std::string& path, std::set<std::string>& used) {
  std::string stem = fs::path(path).stem().string();
  if (stem.empty()) stem = "image";
  std::string s = stem;
  for (int i = 2; used.count(s); ++i) s = stem + "_" + std::to_string(i);
  used.insert(s);
  return s;
}

// What a detect run does: the preset (with --model and --set applied), the images (files or
// the sample) and where the results go.
struct DetectOptions {
  std::string preset_name;
  vision::DetectorConfig config;
  std::vector<std::string> settings;  // --set NAME=VALUE, as given
  bool sample = false;                // the built-in synthetic face instead of files
  double mouth_open = 1.0;            // the sample's mouth opening, 0..1
  bool as_json = false;               // one JSON record per image on stdout
  fs::path out_dir;
};

DetectOptions detect_options(const Args& args) {
  DetectOptions o;
  o.sample = args.has("sample");
  if (!o.sample && args.positional().empty())
    throw UsageError("give at least one IMAGE, or --sample");
  if (o.sample && !args.positional().empty())
    throw UsageError("--sample renders its own image: give no IMAGE with it");
  o.preset_name = args.get_or("preset", "default");
  try {
    o.config = vision::DetectorConfig::preset(o.preset_name);
  } catch (const ConfigError& e) {
    throw UsageError(std::string("--preset: ") + e.what());
  }
  if (args.has("model") && !o.config.learned_alignment)
    throw UsageError("--model is the default preset's alignment model; preset '" + o.preset_name +
                     "' does not use it");
  if (const auto mf = args.get("model"))
    o.config.align_model = std::make_shared<const vision::AlignModel>(io::read_align_model(*mf));
  o.settings = args.get_all("set");
  apply_settings(o.settings, o.preset_name, o.config);

  o.mouth_open = args.get_double("mouth-open", 1.0);
  if (!(o.mouth_open >= 0.0 && o.mouth_open <= 1.0))
    throw UsageError("--mouth-open must be in 0..1");
  o.as_json = args.has("json");
  o.out_dir = args.get_or("out", "out/detect");
  return o;
}

// Runs the detector on one image after another: each one's annotated image and JSON record
// in the output folder, a line (or the record) on stdout, a failure named on stderr.
class DetectRun {
 public:
  explicit DetectRun(const DetectOptions& o) : opt_(o), detector_(o.config) {}

  int failures() const { return failures_; }

  void fail(const std::string& name, const std::string& why, json rec) {
    ++failures_;
    std::cerr << "mealassist detect: " << why << "\n";
    rec["file"] = name;
    rec["error"] = why;
    if (opt_.as_json) std::cout << rec.dump() << "\n";
  }

  void process(const std::string& name, const cv::Mat& bgr, const json& extra) {
    const auto started = std::chrono::steady_clock::now();
    const std::string detected_at = utc_now();
    const DetectionResult& r = detector_.detect(io::view_of(bgr));
    const double detect_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started)
            .count();
    if (const std::string why = refusal(name, bgr, r); !why.empty()) {
      fail(name, why,
           json{{"width", bgr.cols},
                {"height", bgr.rows},
                {"preset", opt_.preset_name},
                {"reason", std::string(vision::to_string(r.reason))},
                {"block_px", r.block_px},
                {"min_px", kMinMosaicBlocks * r.block_px}});
      return;
    }
    json rec{{"file", name},
             {"width", bgr.cols},
             {"height", bgr.rows},
             {"preset", opt_.preset_name},
             {"version", kVersionText},
             {"detected_at", detected_at},
             {"detect_ms", std::round(detect_ms * 1000.0) / 1000.0}};
    if (!opt_.settings.empty())
      rec["settings"] = opt_.settings;  // the preset's fields changed by --set
    rec.update(to_json(r, opt_.config.learned_alignment));
    rec.update(extra);
    write_outputs(name, bgr, r, rec);
    if (opt_.as_json)
      std::cout << rec.dump() << "\n";
    else
      std::cout << human_line(name, r) << "\n";
  }

  // The built-in synthetic face (its truth in the record), written as sample.png too.
  void run_sample() {
    io::SyntheticFaceParams p;
    p.mouth_open = opt_.mouth_open;
    const io::SyntheticFace face = io::render_synthetic_face(p);
    const auto& t = face.truth;
    json truth{{"truth",
                {{"nostril_left", {t.nostril_left.x, t.nostril_left.y}},
                 {"nostril_right", {t.nostril_right.x, t.nostril_right.y}},
                 {"mouth_centre", {t.mouth_centre.x, t.mouth_centre.y}},
                 {"mouth_open", t.mouth_open},
                 {"face_box",
                  {{"x", t.face_box.x},
                   {"y", t.face_box.y},
                   {"width", t.face_box.width},
                   {"height", t.face_box.height}}}}}};
    const fs::path sample_path = opt_.out_dir / "sample.png";
    if (!cv::imwrite(sample_path.string(), face.bgr))
      throw IoError("cannot write '" + sample_path.string() + "'");
    process("sample.png", face.bgr, truth);
  }

  // One image file; its failure, out of memory included, is named and the run goes on.
  void run_file(const std::string& path) {
    try {
      cv::Mat bgr;
      try {
        bgr = io::load_color_image(path);
      } catch (const IoError& e) {
        fail(path, e.what(), json::object());
        return;
      }
      process(path, bgr, json::object());
    } catch (const std::bad_alloc&) {
      fail(path, "image '" + path + "': not enough memory to process it", json::object());
    } catch (const cv::Exception& e) {
      fail(path, "image '" + path + "': OpenCV failed on it (" + e.err + ")", json::object());
    }
  }

 private:
  // DIR/<stem>_detect.png (annotated, scaled down when wide) and DIR/<stem>.json (rec, which
  // gets the annotated image's path and scale).
  void write_outputs(const std::string& name, const cv::Mat& bgr, const DetectionResult& r,
                     json& rec) {
    const std::string stem = unique_stem(name, used_);
    const fs::path img_path = opt_.out_dir / (stem + "_detect.png");
    const fs::path json_path = opt_.out_dir / (stem + ".json");
    rec["annotated"] = img_path.string();
    bool ok = false;
    try {
      double scale = 1.0;
      const cv::Mat written = annotated_for_file(annotate(bgr, r), scale);
      // annotated pixel = image pixel * annotated_scale (1: not scaled)
      rec["annotated_scale"] = std::round(scale * 1e6) / 1e6;
      ok = cv::imwrite(img_path.string(), written);
    } catch (const cv::Exception&) {
      ok = false;
    }
    if (!ok) throw IoError("cannot write '" + img_path.string() + "'");
    std::ofstream jf(json_path);
    jf << rec.dump(2) << "\n";
    if (!jf) throw IoError("cannot write '" + json_path.string() + "'");
  }

  const DetectOptions& opt_;
  vision::Detector detector_;
  std::set<std::string> used_;  // the output stems so far
  int failures_ = 0;
};

}  // namespace

int cmd_detect(const Argv& argv) {
  const Args args(argv, {"out", "preset", "mouth-open", "model", "set"}, {"json", "sample", "help"},
                  {{"-o", "--out"}}, {"set"});
  if (args.has("help")) {
    std::cout << kUsage;
    return 0;
  }
  const DetectOptions opt = detect_options(args);
  std::error_code ec;
  fs::create_directories(opt.out_dir, ec);
  if (ec || !fs::is_directory(opt.out_dir))
    throw IoError("cannot create output folder '" + opt.out_dir.string() + "'" +
                  (ec ? ": " + ec.message() : std::string()));

  DetectRun run(opt);
  if (opt.sample) run.run_sample();
  for (const std::string& path : args.positional()) run.run_file(path);
  std::cout.flush();
  return run.failures() ? 1 : 0;
}

}  // namespace mealassist::app
