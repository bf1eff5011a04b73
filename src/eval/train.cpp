#include "mealassist/eval/train.hpp"

#include <dlib/image_processing.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <random>
#include <sstream>

#include "mealassist/common/error.hpp"
#include "mealassist/eval/dataset.hpp"
#include "mealassist/eval/landmarks.hpp"
#include "mealassist/eval/leaf_basis.hpp"
#include "mealassist/eval/spoon.hpp"
#include "mealassist/io/align_model_file.hpp"
#include "mealassist/io/image_file.hpp"
#include "mealassist/io/synthetic_face.hpp"
#include "mealassist/vision/detector.hpp"
#include "mealassist/vision/landmarks68.hpp"

namespace fs = std::filesystem;

namespace mealassist::eval {

const std::array<int, 68> kMirror68 = {
    16, 15, 14, 13, 12, 11, 10, 9,  8,  7,  6,  5,  4, 3, 2, 1, 0,  // jaw
    26, 25, 24, 23, 22, 21, 20, 19, 18, 17,                         // brows
    27, 28, 29, 30,                                                 // nose bridge
    35, 34, 33, 32, 31,                                             // nose base
    45, 44, 43, 42, 47, 46, 39, 38, 37, 36, 41, 40,                 // eyes
    54, 53, 52, 51, 50, 49, 48, 59, 58, 57, 56, 55,                 // outer lips
    64, 63, 62, 61, 60, 67, 66, 65};                                // inner lips

namespace {

using vision::AlignModel;
using vision::PointF;
using vision::Shape68;
using vision::Window;

struct Sample {
  cv::Mat bgr;                  // 640 x 480 crop
  Shape68 truth{};              // vision pixels (centres at +0.5)
  int open = -1;                // 1 open, 0 closed, -1 unknown
  double ratio = std::nan("");  // true inner-lip gap / mouth width (human points, drawn faces)
  double iod = 1.0;
  Window truth_window;
  bool drawn = false;  // a drawn face (add_drawn_faces), not a photograph
};

vision::RgbView view_of(const cv::Mat& m) {
  return {m.data, m.cols, m.rows, m.step[0], vision::ChannelOrder::bgr};
}

// Nostril-midpoint and mouth-centre error of a shape, the larger, over the IOD.
double key_error(const Shape68& s, const Sample& t) {
  const auto a = vision::derive(s), b = vision::derive(t.truth);
  const double en =
      std::hypot(a.nostril_mid.x - b.nostril_mid.x, a.nostril_mid.y - b.nostril_mid.y);
  const double em = std::hypot(a.mouth.x - b.mouth.x, a.mouth.y - b.mouth.y);
  return std::max(en, em) / t.iod;
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Ridge regression: W = (X^T X + lambda I')^-1 X^T Y, I' without the bias row (last column of X).
cv::Mat ridge(const cv::Mat& X, const cv::Mat& Y, double rel) {
  cv::Mat XtX, XtY;
  cv::mulTransposed(X, XtX, true);
  XtY = X.t() * Y;
  const int d = X.cols;
  double tr = 0;
  for (int i = 0; i + 1 < d; ++i) tr += XtX.at<double>(i, i);
  const double lambda = rel * tr / std::max(1, d - 1);
  for (int i = 0; i + 1 < d; ++i) XtX.at<double>(i, i) += lambda;
  cv::Mat W;
  if (!cv::solve(XtX, XtY, W, cv::DECOMP_CHOLESKY)) cv::solve(XtX, XtY, W, cv::DECOMP_SVD);
  return W;
}

vision::LinearMap to_map(const cv::Mat& W) {
  vision::LinearMap m;
  m.rows = W.rows;
  m.cols = W.cols;
  std::vector<float>& w = m.w.edit();
  w.resize(static_cast<std::size_t>(W.rows) * static_cast<std::size_t>(W.cols));
  for (int r = 0; r < W.rows; ++r)
    for (int c = 0; c < W.cols; ++c)
      w[static_cast<std::size_t>(r) * static_cast<std::size_t>(W.cols) +
        static_cast<std::size_t>(c)] = static_cast<float>(W.at<double>(r, c));
  return m;
}

// Appends a descriptor as a row of X, with a trailing 1 (the bias input).
void push_row(const std::vector<float>& desc, cv::Mat& X) {
  const int len = static_cast<int>(desc.size());
  cv::Mat row(1, len + 1, CV_64F);
  for (int i = 0; i < len; ++i) row.at<double>(0, i) = desc[static_cast<std::size_t>(i)];
  row.at<double>(0, len) = 1.0;
  X.push_back(row);
}

std::vector<fs::path> list_images(const std::vector<fs::path>& paths) {
  std::vector<fs::path> out;
  auto is_img = [](const fs::path& p) {
    auto e = p.extension().string();
    std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
    return e == ".jpg" || e == ".jpeg" || e == ".png" || e == ".webp";
  };
  for (const auto& p : paths) {
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      std::vector<fs::path> v;
      for (const auto& e : fs::directory_iterator(p, ec))
        if (e.is_regular_file(ec) && is_img(e.path())) v.push_back(e.path());
      std::sort(v.begin(), v.end());
      out.insert(out.end(), v.begin(), v.end());
    } else if (fs::is_regular_file(p, ec)) {
      out.push_back(p);
    } else {
      throw IoError("face-free photo " + p.string() + ": not a readable file or folder");
    }
  }
  return out;
}

// Calls fn(view) on every face-free view (evaluate's crops) of every readable photo of
// opt.negatives; unreadable files go to sum.skipped once (`note`). Returns the photos read.
int for_each_face_free_view(const TrainOptions& opt, TrainSummary& sum, bool note,
                            const std::function<void(const cv::Mat&)>& fn) {
  int photos = 0;
  for (const auto& p : list_images(opt.negatives)) {
    std::string why;
    const cv::Mat img = io::try_load_image_bgr(p.string(), why);
    if (img.empty()) {
      if (note) sum.skipped.push_back(p.string() + ": " + why);
      continue;
    }
    ++photos;
    for (const CropTransform& t : face_free_views(img.size(), opt.crop))
      fn(render_crop(img, t, opt.crop));
  }
  return photos;
}

// dlib's shape_predictor_trainer on the crops' grey images (the trees' own grey), one object
// per starting window: its square as the rectangle, the true points rounded to pixel indices
// (dlib's convention: a pixel's centre at its integer index, ours at +0.5).
using GreyImages = dlib::array<dlib::array2d<unsigned char>>;

GreyImages grey_images(const std::vector<Sample>& samples) {
  GreyImages images;
  images.resize(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const cv::Mat& b = samples[i].bgr;
    images[i].set_size(b.rows, b.cols);
    for (int y = 0; y < b.rows; ++y) {
      const std::uint8_t* p = b.ptr<std::uint8_t>(y);
      for (int x = 0; x < b.cols; ++x)
        images[i][y][x] = vision::ert_grey(p[3 * x + 2], p[3 * x + 1], p[3 * x]);
    }
  }
  return images;
}

// A window's square as dlib's rectangle (pixel-index coordinates).
dlib::rectangle dlib_square(const Window& w) {
  const long l = std::lround(w.cx - 0.5 - w.side / 2), t = std::lround(w.cy - 0.5 - w.side / 2);
  const long side = std::max(4L, std::lround(w.side));
  return {l, t, l + side, t + side};
}

// A cascade of N points: its leaves in the basis of k principal directions per level (none
// for k = 0; levels that have a basis already keep it), logged as `what`.
template <std::size_t N>
void compress_trees(std::vector<vision::ErtLevel>& levels, int k, const std::string& what,
                    const std::function<void(const std::string&)>& log) {
  if (k == 0 || levels.empty() || levels.front().components > 0) return;
  const double lost = compress_leaves(levels, 2 * N, k);
  log(what + ": leaves in " + std::to_string(k) + " principal directions per level, at most " +
      std::to_string(100 * lost) + " % of a level's leaves left out");
}

// dlib's trainer with the tree options (levels, trees, oversampling given: the 68-point trees
// and the lip trees differ in them).
dlib::shape_predictor_trainer tree_trainer(const TrainOptions& opt, int levels, int trees,
                                           int oversampling) {
  dlib::shape_predictor_trainer tr;
  tr.set_cascade_depth(static_cast<unsigned long>(levels));
  tr.set_num_trees_per_cascade_level(static_cast<unsigned long>(trees));
  tr.set_tree_depth(static_cast<unsigned long>(opt.tree_depth));
  tr.set_feature_pool_size(static_cast<unsigned long>(opt.tree_pool));
  tr.set_oversampling_amount(static_cast<unsigned long>(oversampling));
  tr.set_nu(opt.tree_nu);
  tr.set_num_test_splits(static_cast<unsigned long>(opt.tree_splits));
  tr.set_num_threads(static_cast<unsigned long>(std::max(1, opt.threads)));
  tr.set_random_seed(std::to_string(opt.seed));
  tr.be_verbose();  // dlib prints its time-remaining estimate: the trees take most of a training
  return tr;
}

template <class Start>
void train_trees(const TrainOptions& opt, const std::vector<Sample>& samples,
                 const std::vector<Start>& starts, AlignModel& m,
                 const std::function<void(const std::string&)>& log) {
  const GreyImages images = grey_images(samples);
  std::vector<std::vector<dlib::full_object_detection>> objects(samples.size());
  std::vector<int> taken(samples.size(), 0);
  for (const Start& s : starts) {
    if (taken[s.sample] >= opt.tree_starts) continue;
    ++taken[s.sample];
    std::vector<dlib::point> parts;
    for (const PointF& p : samples[s.sample].truth)
      parts.emplace_back(std::lround(p.x - 0.5), std::lround(p.y - 0.5));
    objects[s.sample].emplace_back(dlib_square(s.window), parts);
  }
  dlib::shape_predictor_trainer tr =
      tree_trainer(opt, opt.tree_levels, opt.trees, opt.tree_oversampling);
  log("trees: " + std::to_string(opt.tree_levels) + " levels x " + std::to_string(opt.trees) +
      " trees of depth " + std::to_string(opt.tree_depth) + " on " +
      std::to_string(samples.size()) + " crops");
  const dlib::shape_predictor sp = tr.train(images, objects);
  ert_from_dlib(sp, m);
  compress_trees<vision::kShapePoints>(m.ert, opt.leaf_components, "trees", log);
}

}  // namespace

namespace {

// dlib's N-point shape predictor as levels of the program's trees (and their first shape);
// `what` names the cascade in the errors.
template <std::size_t N>
void levels_from_dlib(const dlib::shape_predictor& sp, const std::string& what,
                      std::array<PointF, N>& mean, std::vector<vision::ErtLevel>& out) {
  // dlib keeps the parts private; its serialised form is: version, initial shape, forests,
  // anchor indices, deltas.
  std::stringstream ss;
  dlib::serialize(sp, ss);
  int version = 0;
  dlib::matrix<float, 0, 1> initial;
  std::vector<std::vector<dlib::impl::regression_tree>> forests;
  std::vector<std::vector<unsigned long>> anchors;
  std::vector<std::vector<dlib::vector<float, 2>>> deltas;
  dlib::deserialize(version, ss);
  dlib::deserialize(initial, ss);
  dlib::deserialize(forests, ss);
  dlib::deserialize(anchors, ss);
  dlib::deserialize(deltas, ss);
  const std::string bad = "dlib shape predictor: ";
  if (version != 1 || initial.size() != static_cast<long>(2 * N) || forests.empty() ||
      forests.size() > 32 || anchors.size() != forests.size() || deltas.size() != forests.size())
    throw ConfigError(bad + "not a " + what + " model this program can convert");
  std::vector<vision::ErtLevel> levels;
  for (std::size_t l = 0; l < forests.size(); ++l) {
    vision::ErtLevel lv;
    if (deltas[l].size() != anchors[l].size() || anchors[l].size() < 2 || anchors[l].size() > 4096)
      throw ConfigError(bad + "level " + std::to_string(l + 1) + " has a bad feature pixel list");
    for (std::size_t i = 0; i < anchors[l].size(); ++i) {
      if (anchors[l][i] >= N) throw ConfigError(bad + "a feature anchor beyond the " + what);
      lv.anchor.push_back(static_cast<std::uint8_t>(anchors[l][i]));
      lv.delta.push_back({deltas[l][i].x(), deltas[l][i].y()});
    }
    if (forests[l].empty()) throw ConfigError(bad + "an empty cascade level");
    const std::size_t leaves = forests[l][0].leaf_values.size();
    int depth = 0;
    while (depth < 9 && (std::size_t{1} << depth) < leaves) ++depth;
    if (depth < 1 || depth > 8 || (std::size_t{1} << depth) != leaves)
      throw ConfigError(bad + "trees of depth other than 1..8");
    lv.depth = depth;
    std::vector<float> values;
    for (const auto& tree : forests[l]) {
      if (tree.leaf_values.size() != leaves || tree.splits.size() + 1 != leaves)
        throw ConfigError(bad + "trees of different depths in one level");
      for (const auto& split : tree.splits) {
        if (split.idx1 >= anchors[l].size() || split.idx2 >= anchors[l].size())
          throw ConfigError(bad + "a split reads a pixel beyond its level's list");
        lv.splits.push_back({static_cast<std::uint16_t>(split.idx1),
                             static_cast<std::uint16_t>(split.idx2), split.thresh});
      }
      for (const auto& leaf : tree.leaf_values) {
        if (leaf.size() != static_cast<long>(2 * N))
          throw ConfigError(bad + "a leaf is not " + what);
        for (long k = 0; k < leaf.size(); ++k) values.push_back(leaf(k));
      }
    }
    lv.set_leaves(values);
    levels.push_back(std::move(lv));
  }
  for (std::size_t k = 0; k < N; ++k)
    mean[k] = {initial(static_cast<long>(2 * k)), initial(static_cast<long>(2 * k + 1))};
  out = std::move(levels);
}

}  // namespace

void ert_from_dlib(const dlib::shape_predictor& sp, vision::AlignModel& m) {
  levels_from_dlib<vision::kShapePoints>(sp, "68-point", m.ert_mean, m.ert);
}

void open_lips(vision::Shape68& s, double ratio) {
  const vision::PointF l = s[48], r = s[54];
  const double w = std::hypot(r.x - l.x, r.y - l.y);
  if (!(w > 1e-6) || !std::isfinite(ratio)) return;
  const double nx = -(r.y - l.y) / w, ny = (r.x - l.x) / w;  // across the mouth, downwards
  double gap = 0;
  for (const auto& [up, low] : vision::lm::kInnerLipPairs)
    gap += ((s[low].x - s[up].x) * nx + (s[low].y - s[up].y) * ny) / 3.0;
  const double half = (ratio * w - gap) / 2;
  for (int k : {49, 50, 51, 52, 53, 61, 62, 63}) s[k].x -= half * nx, s[k].y -= half * ny;
  for (int k : {55, 56, 57, 58, 59, 65, 66, 67}) s[k].x += half * nx, s[k].y += half * ny;
}

int lip_copies(double ratio, int weight) noexcept {
  if (!std::isfinite(ratio) || weight <= 1) return 1;
  const double ramp = std::clamp((ratio - 0.15) / 0.15, 0.0, 1.0);
  return 1 + static_cast<int>(std::lround((weight - 1) * ramp));
}

vision::Shape68 drawn_face_points(const vision::Shape68& mean_shape,
                                  const io::SyntheticFaceTruth& t) {
  const auto mean_of = [&](int a, int b) {
    PointF q{};
    for (int k = a; k <= b; ++k)
      q.x += mean_shape[static_cast<std::size_t>(k)].x,
          q.y += mean_shape[static_cast<std::size_t>(k)].y;
    return PointF{q.x / (b - a + 1), q.y / (b - a + 1)};
  };
  // Mean-shape counterparts of the drawn pupils, nostrils and mouth centre.
  const std::array<PointF, 5> src = {mean_of(36, 41), mean_of(42, 47), mean_of(31, 32),
                                     mean_of(34, 35), mean_of(48, 67)};
  const std::array<PointF, 5> dst = {
      PointF{t.eye_left.x, t.eye_left.y}, PointF{t.eye_right.x, t.eye_right.y},
      PointF{t.nostril_left.x, t.nostril_left.y}, PointF{t.nostril_right.x, t.nostril_right.y},
      PointF{t.mouth_centre.x, t.mouth_centre.y}};
  // Least-squares similarity src -> dst (complex-number form: z' = a z + b).
  PointF ms{}, md{};
  for (std::size_t q = 0; q < 5; ++q)
    ms.x += src[q].x / 5, ms.y += src[q].y / 5, md.x += dst[q].x / 5, md.y += dst[q].y / 5;
  double num_re = 0, num_im = 0, den = 0;
  for (std::size_t q = 0; q < 5; ++q) {
    const double sx = src[q].x - ms.x, sy = src[q].y - ms.y, dx = dst[q].x - md.x,
                 dy = dst[q].y - md.y;
    num_re += sx * dx + sy * dy;
    num_im += sx * dy - sy * dx;
    den += sx * sx + sy * sy;
  }
  const double are = num_re / den, aim = num_im / den;
  vision::Shape68 out;
  for (std::size_t q = 0; q < 68; ++q) {
    const double sx = mean_shape[q].x - ms.x, sy = mean_shape[q].y - ms.y;
    out[q] = {md.x + are * sx - aim * sy, md.y + aim * sx + are * sy};
  }
  // The fit leaves each of the five a residual; the mouth, where the spoon goes, is moved onto
  // the drawn mouth centre (without it the lip trees placed the drawn mouths about 3.5 px high).
  const PointF mouth = vision::derive(out).mouth;
  for (int k = 48; k <= 67; ++k)
    out[k].x += t.mouth_centre.x - mouth.x, out[k].y += t.mouth_centre.y - mouth.y;
  open_lips(out, t.opening_ratio);
  return out;
}

void lips_from_dlib(const dlib::shape_predictor& sp, vision::AlignModel& m) {
  levels_from_dlib<vision::kLipPoints>(sp, "20-point lip", m.lip_mean, m.lips);
}

void write_align_model(const AlignModel& m, const fs::path& file) {
  const auto bytes = m.serialize();
  (void)AlignModel::parse(bytes);  // what is written must read back
  const fs::path tmp = file.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw IoError("model " + tmp.string() + ": cannot write");
    f.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
    if (!f) throw IoError("model " + tmp.string() + ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, file, ec);
  if (ec)
    throw IoError("model: cannot move " + tmp.string() + " to " + file.string() + ": " +
                  ec.message());
}

// A window of a training crop (or a face-free photo) as the scan gates see it: each gate's
// input on the way through the stages.
struct GateWindow {
  std::vector<float> in;
  int crop;  // index among the crops with a good window; -1 none
  bool good;
  bool face_free;
};

// A gate's threshold: gate_keep of the crops with a good window still alive keep one (sc: each
// alive window's score, as the detector scores it with LinearMap::apply1).
float gate_threshold(const vision::LinearMap& gate, const std::vector<GateWindow>& wins,
                     const std::vector<char>& alive, std::size_t at, std::size_t len, int crops,
                     double gate_keep, std::vector<double>& sc) {
  // Scored exactly as the detector scores it (LinearMap::apply1).
  auto score = [&](const GateWindow& w) {
    return gate.apply1(std::span<const float>(w.in).subspan(at, len));
  };
  sc.assign(wins.size(), 0.0);
  std::vector<double> best(static_cast<std::size_t>(crops), -1e300);
  std::vector<char> has(static_cast<std::size_t>(crops), 0);
  for (std::size_t i = 0; i < wins.size(); ++i) {
    if (!alive[i]) continue;
    sc[i] = score(wins[i]);
    if (wins[i].good) {
      const auto c = static_cast<std::size_t>(wins[i].crop);
      best[c] = std::max(best[c], sc[i]);
      has[c] = 1;
    }
  }
  std::vector<double> b;
  for (std::size_t c = 0; c < best.size(); ++c)
    if (has[c]) b.push_back(best[c]);
  std::sort(b.begin(), b.end());
  const std::size_t drop =
      static_cast<std::size_t>((1.0 - gate_keep) * static_cast<double>(b.size()));
  // Just below the best score of the lowest crop kept: it and every crop above pass (>).
  return std::nextafter(static_cast<float>(b[std::min(drop, b.size() - 1)]), -1e30f);
}

// What passed gate k (summary and log).
void note_gate_pass(std::size_t k, int pos, int neg, const std::vector<GateWindow>& wins,
                    const std::vector<char>& alive, int crops, int all_bad, int all_free,
                    TrainSummary& sum, const std::function<void(const std::string&)>& log) {
  std::vector<char> kept(static_cast<std::size_t>(crops), 0);
  for (std::size_t i = 0; i < wins.size(); ++i)
    if (alive[i] && wins[i].good) kept[static_cast<std::size_t>(wins[i].crop)] = 1;
  sum.gate_crops = crops;
  sum.gate_crop_pass =
      static_cast<double>(std::count(kept.begin(), kept.end(), 1)) / std::max(1, crops);
  int bad_pass = 0, free_pass = 0;
  for (std::size_t i = 0; i < wins.size(); ++i)
    if (alive[i] && !wins[i].good) {
      ++bad_pass;
      free_pass += wins[i].face_free ? 1 : 0;
    }
  sum.gate_bad_pass = static_cast<double>(bad_pass) / std::max(1, all_bad);
  sum.gate_free_pass = all_free > 0 ? static_cast<double>(free_pass) / all_free : std::nan("");
  log("scan gate " + std::to_string(k + 1) + ": " + std::to_string(pos) + " good and " +
      std::to_string(neg) + " bad windows in; after it, crops with a good window " +
      std::to_string(sum.gate_crop_pass) + ", bad windows " + std::to_string(sum.gate_bad_pass) +
      ", face-free windows " + std::to_string(sum.gate_free_pass) + " (of " +
      std::to_string(crops) + " crops, " + std::to_string(all_bad) + " bad, " +
      std::to_string(all_free) + " face-free)");
}

// 6b. The scan gates (AlignModel::scan_gate) on the default preset's scan of every training
// crop: a window is good when the stages and trees from it end on the face (key error < 0.15)
// and bad when they end far from it (> 0.4); the windows of the face-free views are bad. Gate
// k is a ridge score (classes weighted alike) on stage k's input, trained on the windows the
// gates before it let through; its threshold lets opt.gate_keep of the crops that still have
// a good window keep their best one.
void train_scan_gates(const TrainOptions& opt, const std::vector<Sample>& samples, AlignModel& m,
                      TrainSummary& sum, const std::function<void(const std::string&)>& log) {
  // Its own random stream: a refit (--refit-open) then trains the same gates as the full
  // training that made the model.
  std::mt19937 rng(opt.seed ^ 0x5CA76A7Eu);
  m.scan_gate.clear();
  m.scan_gate_threshold.clear();
  const std::size_t G = std::min(static_cast<std::size_t>(opt.scan_gates), m.global_stages());
  if (G == 0) return;
  const vision::DetectorConfig dc = vision::DetectorConfig::defaults();
  std::array<Window, vision::kMaxSearchWindows> grid;
  vision::AlignScratch scratch;
  scratch.reserve(m);
  std::vector<std::size_t> off{0};  // gate k's input: floats off[k] .. off[k + 1] of a window's
  for (std::size_t k = 0; k < G; ++k)
    off.push_back(off.back() + static_cast<std::size_t>(vision::stage_input_length(m, k)));
  std::vector<GateWindow> wins;
  constexpr std::size_t kBadPerCrop = 16;
  // Each gate's input on the way through the stages from w; the final shape in sh.
  auto trace = [&](const cv::Mat& img, const Window& w, std::vector<float>& in, Shape68& sh) {
    in.resize(off.back());
    sh = vision::place_mean_shape(m, w);
    return vision::align_recording(view_of(img), m, G, scratch, sh, in);
  };
  int crops = 0;
  for (const Sample& smp : samples) {
    const int n = vision::scan_windows(smp.bgr.cols, smp.bgr.rows, dc.align_search_scales,
                                       dc.align_search_min_side, dc.align_search_step, grid);
    std::vector<GateWindow> good, bad;
    for (int k = 0; k < n; ++k) {
      GateWindow w{{}, -1, false, false};
      Shape68 sh;
      if (!trace(smp.bgr, grid[static_cast<std::size_t>(k)], w.in, sh) ||
          !vision::align_from(view_of(smp.bgr), m, G, m.global_stages() - G, scratch, sh) ||
          !vision::ert_from_window(view_of(smp.bgr), m, scratch, sh))
        continue;
      const double e = key_error(sh, smp);
      if (e < 0.15)
        good.push_back(std::move(w));
      else if (e > 0.4)
        bad.push_back(std::move(w));
    }
    std::shuffle(bad.begin(), bad.end(), rng);
    if (bad.size() > kBadPerCrop) bad.resize(kBadPerCrop);
    if (!good.empty()) ++crops;
    for (GateWindow& w : good) {
      w.crop = crops - 1;
      w.good = true;
      wins.push_back(std::move(w));
    }
    for (GateWindow& w : bad) wins.push_back(std::move(w));
  }
  for_each_face_free_view(opt, sum, false, [&](const cv::Mat& v) {
    const int n = vision::scan_windows(v.cols, v.rows, dc.align_search_scales,
                                       dc.align_search_min_side, dc.align_search_step, grid);
    for (int k = 0; k < n; ++k) {
      GateWindow w{{}, -1, false, true};
      Shape68 sh;
      if (trace(v, grid[static_cast<std::size_t>(k)], w.in, sh)) wins.push_back(std::move(w));
    }
  });
  auto count = [&](auto pred) {
    return static_cast<int>(std::count_if(wins.begin(), wins.end(), pred));
  };
  const int all_bad = count([](const GateWindow& w) { return !w.good; });
  const int all_free = count([](const GateWindow& w) { return w.face_free; });
  std::vector<char> alive(wins.size(), 1);
  for (std::size_t k = 0; k < G; ++k) {
    int pos = 0, neg = 0;
    for (std::size_t i = 0; i < wins.size(); ++i)
      if (alive[i]) (wins[i].good ? pos : neg)++;
    if (pos < 20 || neg < 20) {
      log("scan gate " + std::to_string(k + 1) + ": too few windows (" + std::to_string(pos) +
          " good, " + std::to_string(neg) + " bad): no more gates");
      break;
    }
    // Classes weighted alike: rows scaled by sqrt(0.5 / class size).
    const int len = static_cast<int>(off[k + 1] - off[k]);
    cv::Mat X(pos + neg, len + 1, CV_64F), Y(pos + neg, 1, CV_64F);
    int r = 0;
    for (std::size_t i = 0; i < wins.size(); ++i) {
      if (!alive[i]) continue;
      const double w = std::sqrt(0.5 / (wins[i].good ? pos : neg));
      double* row = X.ptr<double>(r);
      for (int c = 0; c < len; ++c) row[c] = w * wins[i].in[off[k] + static_cast<std::size_t>(c)];
      row[len] = w;
      Y.at<double>(r++, 0) = w * (wins[i].good ? 1.0 : -1.0);
    }
    m.scan_gate.push_back(to_map(ridge(X, Y, opt.ridge)));
    std::vector<double> sc;
    m.scan_gate_threshold.push_back(gate_threshold(m.scan_gate.back(), wins, alive, off[k],
                                                   static_cast<std::size_t>(len), crops,
                                                   opt.gate_keep, sc));
    for (std::size_t i = 0; i < wins.size(); ++i)
      alive[i] = alive[i] && sc[i] > m.scan_gate_threshold.back();
    note_gate_pass(k, pos, neg, wins, alive, crops, all_bad, all_free, sum, log);
  }
}

using Log = std::function<void(const std::string&)>;

// A regression sample: a crop and a start in it, its shape as the training moves it.
struct Start {
  std::size_t sample;
  Shape68 shape;
  Window window;
};

// 5-6 of a refit (replacing the stages, trees and face score): the given model as it is, each
// start aligned the way the detector aligns it.
void align_starts_with(const TrainOptions& opt, AlignModel&& given,
                       const std::vector<Sample>& samples, std::vector<Start>& starts,
                       AlignModel& m, TrainSummary& sum, const Log& log) {
  vision::AlignScratch scratch;
  m = std::move(given);
  compress_trees<vision::kShapePoints>(m.ert, opt.leaf_components, "refit: trees", log);
  m.mouth_spec = {opt.mouth_patch, 4, 9};  // the open score's own window: these options apply
  m.mouth_scale = opt.mouth_scale;
  scratch.reserve(m);
  std::vector<double> errs;
  for (Start& s : starts) {
    if (!vision::align(view_of(samples[s.sample].bgr), m, s.window, scratch, s.shape, true))
      s.shape = vision::place_mean_shape(m, s.window);
    errs.push_back(key_error(s.shape, samples[s.sample]));
  }
  sum.stage_error.push_back(median(errs));
  log("refit: " + opt.refit_open.string() + " aligns the starts, median error " +
      std::to_string(sum.stage_error.back()) + " IOD (training)");
}

// 5. The cascade: the linear stages, then the trees; every start's shape follows, and
// global_shapes holds each one after the global stages and the trees (for the face score).
void train_cascade(const TrainOptions& opt, const std::vector<Sample>& samples,
                   std::vector<Start>& starts, std::vector<Shape68>& global_shapes, AlignModel& m,
                   TrainSummary& sum, const Log& log) {
  vision::AlignScratch scratch;
  std::vector<float> buf;
  // 5. The cascade: trees (dlib's trainer) or ridge regressions.
  scratch.reserve(m);
  for (int st = 0; st < opt.stages + opt.local_stages; ++st) {
    m.stage_local.push_back(st >= opt.stages ? 1 : 0);
    m.stages.push_back({});
    m.stages.back().rows = vision::stage_input_length(m, static_cast<std::size_t>(st)) + 1;
    scratch.reserve(m);
    cv::Mat X, Y;
    std::vector<std::size_t> used;
    const int len = vision::stage_input_length(m, static_cast<std::size_t>(st));
    X.reserve(starts.size());
    for (std::size_t j = 0; j < starts.size(); ++j) {
      const Start& s = starts[j];
      const Window w = m.window_of(s.shape);
      buf.resize(static_cast<std::size_t>(len));
      if (!vision::stage_descriptor(view_of(samples[s.sample].bgr), m, static_cast<std::size_t>(st),
                                    s.shape, scratch, buf))
        continue;
      push_row(buf, X);
      cv::Mat y(1, 136, CV_64F);
      for (std::size_t k = 0; k < 68; ++k) {
        y.at<double>(0, static_cast<int>(2 * k)) =
            (samples[s.sample].truth[k].x - s.shape[k].x) / w.side;
        y.at<double>(0, static_cast<int>(2 * k + 1)) =
            (samples[s.sample].truth[k].y - s.shape[k].y) / w.side;
      }
      Y.push_back(y);
      used.push_back(j);
    }
    if (X.rows < 20)
      throw ConfigError("train: stage " + std::to_string(st + 1) + " has only " +
                        std::to_string(X.rows) + " usable windows (need >= 20)");
    m.stages.back() = to_map(ridge(X, Y, opt.ridge));
    std::vector<double> errs;
    for (Start& s : starts) {
      vision::align_from(view_of(samples[s.sample].bgr), m, static_cast<std::size_t>(st), 1,
                         scratch, s.shape);
      errs.push_back(key_error(s.shape, samples[s.sample]));
    }
    sum.stage_error.push_back(median(errs));
    if (st + 1 == opt.stages)
      for (std::size_t j = 0; j < starts.size(); ++j) global_shapes[j] = starts[j].shape;
    log("stage " + std::to_string(st + 1) + ": " + std::to_string(X.rows) +
        " windows, median error " + std::to_string(sum.stage_error.back()) + " IOD");
  }

  // 5b. The trees, from the windows of the global stages' shapes.
  if (opt.tree_levels > 0) {
    std::vector<Start> tree_starts = starts;
    for (std::size_t j = 0; j < starts.size(); ++j)
      tree_starts[j].window = m.window_of(global_shapes[j]);
    train_trees(opt, samples, tree_starts, m, log);
    scratch.reserve(m);
    std::vector<double> errs;
    for (std::size_t j = 0; j < starts.size(); ++j) {
      Start& s = starts[j];
      if (!vision::align(view_of(samples[s.sample].bgr), m, s.window, scratch, s.shape))
        s.shape = global_shapes[j];
      global_shapes[j] = s.shape;
      errs.push_back(key_error(s.shape, samples[s.sample]));
    }
    sum.stage_error.push_back(median(errs));
    log("trees: median error " + std::to_string(sum.stage_error.back()) + " IOD (training)");
  }
}

// 6. Face score: aligned training faces against face-free photos and misplaced starts.
void train_face_score(const TrainOptions& opt, const std::vector<Sample>& samples,
                      const std::vector<Start>& starts, const std::vector<Shape68>& global_shapes,
                      vision::Detector& det, std::mt19937& rng, AlignModel& m, TrainSummary& sum,
                      const Log& log) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  vision::AlignScratch scratch;
  std::vector<float> buf;
  cv::Mat FX, FY;
  std::vector<double> pos_scores;
  m.face_parts = opt.face_parts ? 1 : 0;
  scratch.reserve(m);
  auto add_face_row = [&](const cv::Mat& img, const Shape68& shape, double label) {
    buf.resize(static_cast<std::size_t>(vision::face_input_length(m)));
    if (!vision::face_descriptor(view_of(img), m, shape, scratch, buf)) return;
    push_row(buf, FX);
    FY.push_back(cv::Mat(1, 1, CV_64F, cv::Scalar(label)));
    (label > 0 ? sum.face_pos : sum.face_neg)++;
  };
  for (std::size_t j = 0; j < starts.size(); ++j) {
    const Start& s = starts[j];
    const double e = key_error(global_shapes[j], samples[s.sample]);
    if (e < 0.15)
      add_face_row(samples[s.sample].bgr, global_shapes[j], 1.0);
    else if (e > 0.4)
      add_face_row(samples[s.sample].bgr, global_shapes[j], -1.0);
  }
  // Starts far from the face in the training crops.
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const Window& t = samples[i].truth_window;
    for (int k = 0; k < 2; ++k) {
      const double side = t.side * std::exp(0.6 * U(rng));
      const double ang = 3.14159265 * U(rng), dist = t.side * (0.9 + 0.4 * (U(rng) + 1));
      Shape68 sh;  // the run-time path: the global stages, then the trees
      if (!vision::align(view_of(samples[i].bgr), m,
                         {t.cx + dist * std::cos(ang), t.cy + dist * std::sin(ang), side}, scratch,
                         sh))
        continue;
      if (key_error(sh, samples[i]) > 0.4) add_face_row(samples[i].bgr, sh, -1.0);
    }
  }
  // Face-free photos: each view, the skin rectangle's start and random starts.
  const int neg_photos = for_each_face_free_view(opt, sum, true, [&](const cv::Mat& v) {
    std::vector<Window> ws;
    const auto& r = det.detect(view_of(v));
    if (!r.coarse_face.empty()) ws.push_back(m.initial_window(r.coarse_face));
    for (int k = 0; k < 12; ++k) {
      const double side = v.cols * (0.25 + 0.35 * (U(rng) + 1));
      ws.push_back({v.cols * (0.5 + 0.4 * U(rng)), v.rows * (0.5 + 0.4 * U(rng)), side});
    }
    for (const Window& w : ws) {
      Shape68 sh;
      if (vision::align(view_of(v), m, w, scratch, sh)) add_face_row(v, sh, -1.0);
    }
  });
  if (neg_photos == 0) throw ConfigError("train: no readable face-free photo (--negatives)");
  log("face score: " + std::to_string(sum.face_pos) + " faces, " + std::to_string(sum.face_neg) +
      " non-faces (" + std::to_string(neg_photos) + " face-free photos)");
  if (sum.face_pos < 20 || sum.face_neg < 20)
    throw ConfigError("train: the face score needs >= 20 aligned faces and >= 20 non-faces (got " +
                      std::to_string(sum.face_pos) + " and " + std::to_string(sum.face_neg) +
                      "): more faces, more stages or a smaller --ridge");
  {
    // Balance the classes by weighting rows.
    const double wp = 0.5 / std::max(1, sum.face_pos), wn = 0.5 / std::max(1, sum.face_neg);
    cv::Mat Xw = FX.clone(), Yw = FY.clone();
    for (int r = 0; r < Xw.rows; ++r) {
      const double w = std::sqrt(FY.at<double>(r, 0) > 0 ? wp : wn);
      Xw.row(r) *= w;
      Yw.row(r) *= w;
    }
    m.face = to_map(ridge(Xw, Yw, opt.ridge));
  }
  std::vector<double> neg_scores;
  for (int r = 0; r < FX.rows; ++r) {
    double v = 0;
    for (int c = 0; c < FX.cols; ++c)
      v += FX.at<double>(r, c) * m.face.w[static_cast<std::size_t>(c)];
    (FY.at<double>(r, 0) > 0 ? pos_scores : neg_scores).push_back(v);
  }
  std::sort(pos_scores.begin(), pos_scores.end());
  m.face_threshold = pos_scores[static_cast<std::size_t>((1.0 - opt.keep_faces) *
                                                         static_cast<double>(pos_scores.size()))];
  sum.face_pos_pass =
      static_cast<double>(pos_scores.end() - std::upper_bound(pos_scores.begin(), pos_scores.end(),
                                                              m.face_threshold)) /
      static_cast<double>(pos_scores.size());
  sum.face_neg_pass =
      static_cast<double>(std::count_if(neg_scores.begin(), neg_scores.end(),
                                        [&](double v) { return v > m.face_threshold; })) /
      std::max<double>(1, static_cast<double>(neg_scores.size()));
  log("face threshold " + std::to_string(m.face_threshold) + ": faces pass " +
      std::to_string(sum.face_pos_pass) + ", non-faces pass " + std::to_string(sum.face_neg_pass));
}

// 7a. The opening regressor: ridge from opening_descriptor() to the correction the points'
// own inner-lip gap / mouth width needs (true ratio - points' ratio), on the aligned mouths of
// crops whose ratio is known (opt.opening). X rows with the bias, Y the true ratios, base the
// points' ratios.
void train_opening(const TrainOptions& opt, const cv::Mat& X, const std::vector<double>& truth,
                   const std::vector<double>& base, AlignModel& m, TrainSummary& sum,
                   const Log& log) {
  m.opening = {};
  sum.opening_samples = X.rows;
  if (!opt.opening) return;
  if (X.rows < 20) {
    log("opening regressor: only " + std::to_string(X.rows) + " mouths with a known ratio, none");
    return;
  }
  cv::Mat Y(X.rows, 1, CV_64F);
  for (int r = 0; r < X.rows; ++r)
    Y.at<double>(r, 0) = truth[static_cast<std::size_t>(r)] - base[static_cast<std::size_t>(r)];
  m.opening = to_map(ridge(X, Y, opt.opening_ridge));
  std::vector<double> err, err_points;
  for (int r = 0; r < X.rows; ++r) {
    double v = 0;
    for (int c = 0; c < X.cols; ++c)
      v += X.at<double>(r, c) * m.opening.w[static_cast<std::size_t>(c)];
    const std::size_t i = static_cast<std::size_t>(r);
    err.push_back(std::abs(std::clamp(base[i] + v, 0.0, 1.0) - truth[i]));
    err_points.push_back(std::abs(base[i] - truth[i]));
  }
  sum.opening_train_error = median(err);
  log("opening regressor: " + std::to_string(X.rows) + " mouths, median error " +
      std::to_string(sum.opening_train_error) + " (the points' own ratio " +
      std::to_string(median(err_points)) + "; training)");
}

// 7b. The opening trees: boosted on what the points' ratio and the regressor leave of the
// true ratio (mouth_reading() before them), on the same mouths as the regressor. Their random
// numbers come from a generator of their own, so the rest of a training is the same with or
// without them.
void train_opening_trees(const TrainOptions& opt, const std::vector<Sample>& samples,
                         const std::vector<const Start*>& starts, const std::vector<double>& truth,
                         AlignModel& m, TrainSummary& sum, const Log& log) {
  m.opening_trees = {};
  if (opt.opening_trees.trees == 0 || starts.size() < 20) return;
  std::mt19937 rng(opt.seed + 8);
  vision::ErtLevel lv = opening_tree_pool(opt.opening_trees, rng);
  vision::AlignScratch scratch;
  scratch.reserve(m);
  std::vector<float> pixels, row(lv.pool());
  std::vector<double> target, before;
  for (std::size_t i = 0; i < starts.size(); ++i) {
    const vision::RgbView v = view_of(samples[starts[i]->sample].bgr);
    const double now = vision::mouth_opening(v, m, starts[i]->shape, scratch, false);
    if (!std::isfinite(now) || !vision::opening_tree_pixels(v, lv, starts[i]->shape, row)) continue;
    pixels.insert(pixels.end(), row.begin(), row.end());
    target.push_back(truth[i] - now);
    before.push_back(now);
  }
  if (target.size() < 20) return;
  const std::vector<double> fit = fit_opening_trees(opt.opening_trees, pixels, target, rng, lv);
  m.opening_trees = std::move(lv);
  m.opening_tree_raise = opt.opening_trees.raise;
  std::vector<double> err, err_before;
  for (std::size_t i = 0; i < target.size(); ++i) {
    const double t = target[i] + before[i];
    const double added = std::min(fit[i], m.opening_tree_raise);  // as mouth_opening() adds it
    err.push_back(std::abs(std::clamp(before[i] + added, 0.0, 1.0) - t));
    err_before.push_back(std::abs(target[i]));
  }
  sum.opening_tree_error = median(err);
  log("opening trees: " + std::to_string(opt.opening_trees.trees) + " trees on " +
      std::to_string(target.size()) + " mouths, median error " +
      std::to_string(median(err_before)) + " -> " + std::to_string(sum.opening_tree_error) +
      " (training)");
}

namespace {

// The checks of the options a training reads (a ConfigError names the option).
void check_train_options(const TrainOptions& opt) {
  if (opt.stages < 1 || opt.local_stages < 0 || opt.stages + opt.local_stages > 16)
    throw ConfigError("train: --stages must be >= 1, --local-stages >= 0, together at most 16");
  if (opt.starts < 1 || opt.starts > 64) throw ConfigError("train: --starts must be 1..64");
  if (opt.tree_levels < 0 || opt.tree_levels > 32 || opt.trees < 1 || opt.trees > 10000 ||
      opt.tree_depth < 1 || opt.tree_depth > 8 || opt.tree_pool < 2 || opt.tree_pool > 4096 ||
      opt.tree_starts < 1 || opt.tree_starts > opt.starts || opt.tree_oversampling < 1 ||
      opt.tree_oversampling > 100 || !(opt.tree_nu > 0 && opt.tree_nu <= 1) ||
      opt.tree_splits < 1 || opt.tree_splits > 1000 || opt.threads < 1 || opt.threads > 64)
    throw ConfigError(
        "train: tree options out of range (--tree-levels 0..32, --trees 1..10000, "
        "--tree-depth 1..8, --tree-pool 2..4096, --tree-starts 1..--starts, "
        "--tree-oversampling 1..100, --tree-nu (0, 1], --tree-splits 1..1000, "
        "--threads 1..64)");
  if (opt.leaf_components < 0 || opt.leaf_components >= 2 * vision::kShapePoints ||
      opt.lip_leaf_components < 0 || opt.lip_leaf_components >= 2 * vision::kLipPoints)
    throw ConfigError("train: --leaf-components must be 0..135 and --lip-leaf-components 0..39");
  if (!(opt.gate_keep > 0 && opt.gate_keep <= 1))
    throw ConfigError("train: --gate-keep must be in (0, 1]");
  if (opt.refine_passes < 0 || opt.refine_passes > 4)
    throw ConfigError("train: --refine must be 0..4");
  if (opt.scan_gates < 0 || opt.scan_gates > 8)
    throw ConfigError("train: --scan-gates must be 0..8");
  if (!(opt.ridge > 0) || !(opt.keep_faces > 0 && opt.keep_faces < 1))
    throw ConfigError("train: --ridge must be > 0 and --keep-faces in (0, 1)");
  if (!(std::isfinite(opt.align_window) && opt.align_window > 0.5 && opt.align_window < 10))
    throw ConfigError("train: --align-window must be in (0.5, 10)");
  if (opt.lip_levels < 0 || opt.lip_levels > 32 || opt.lip_trees < 1 || opt.lip_trees > 10000 ||
      opt.lip_oversampling < 1 || opt.lip_oversampling > 100 || opt.lip_open_weight < 1 ||
      opt.lip_open_weight > 20 || !(opt.lip_scale >= 0.5 && opt.lip_scale <= 5))
    throw ConfigError(
        "train: lip tree options out of range (--lip-levels 0..32, --lip-trees 1..10000, "
        "--lip-oversampling 1..100, --lip-open-weight 1..20, --lip-scale 0.5..5)");
  if (opt.opening_open_weight < 1 || opt.opening_open_weight > 20)
    throw ConfigError("train: --opening-open-weight must be 1..20");
  if (opt.opening_patch < 8 || opt.opening_patch > 64 || opt.opening_patch % 4 != 0 ||
      !(opt.opening_scale > 0.2 && opt.opening_scale < 5) ||
      !(opt.opening_ridge > 0 && opt.opening_ridge < 100))
    throw ConfigError(
        "train: --opening-patch must be 8..64, a multiple of 4; --opening-scale in (0.2, 5); "
        "--opening-ridge in (0, 100)");
  check(opt.opening_trees);
}

// The model's descriptor layouts and windows from the options (a refit keeps the given
// model's window geometry, so that the starts land where it expects them).
void set_layout(const TrainOptions& opt, const std::optional<AlignModel>& refit, AlignModel& m) {
  if (opt.patch < 8 || opt.patch > 64 || opt.cell < 2 || opt.patch % opt.cell != 0)
    throw ConfigError("train: --patch must be 8..64 and a multiple of --cell (>= 2)");
  m.face_spec = {opt.patch, opt.cell, 9};
  if (opt.mouth_patch < 8 || opt.mouth_patch > 64 || opt.mouth_patch % 4 != 0 ||
      !(opt.mouth_scale > 0.2 && opt.mouth_scale < 5))
    throw ConfigError(
        "train: --mouth-patch must be 8..64, a multiple of 4; --mouth-scale in (0.2, 5)");
  m.mouth_spec = {opt.mouth_patch, 4, 9};
  m.window_scale = opt.align_window;
  if (refit) m.window_scale = refit->window_scale;  // the starts in the refitted model's geometry
  m.mouth_scale = opt.mouth_scale;
  m.local_spec = {16, 4, 9};
  m.local_scale = 0.22;
  // Eye corners, brows, nose, mouth corners and lips, chin and jaw sides.
  m.local_points = {0, 8, 16, 19, 24, 36, 39, 42, 45, 30, 31, 33, 35, 48, 51, 54, 57, 62, 66};
}

// Extra copies of samples[first .. last), each turned, maybe blurred and with its exposure
// and colour balance changed (TrainOptions::augment).
void add_augmented_copies(const TrainOptions& opt, std::mt19937& rng, std::vector<Sample>& samples,
                          std::size_t first, std::size_t last) {
  for (std::size_t base = first; base < last; ++base) {
    for (int k = 0; k < opt.augment; ++k) {
      const Sample& src = samples[base];
      std::uniform_real_distribution<double> U1(-1.0, 1.0);
      double cx = 0, cy = 0;
      for (const PointF& p : src.truth) cx += p.x, cy += p.y;
      cx /= 68;
      cy /= 68;
      const double ang = opt.max_roll_deg * U1(rng);
      const cv::Mat R = cv::getRotationMatrix2D(
          cv::Point2f(static_cast<float>(cx - 0.5), static_cast<float>(cy - 0.5)), ang, 1.0);
      Sample a;
      cv::warpAffine(src.bgr, a.bgr, R, src.bgr.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
      for (std::size_t q = 0; q < 68; ++q) {
        const double x = src.truth[q].x - 0.5, y = src.truth[q].y - 0.5;
        a.truth[q] = {R.at<double>(0, 0) * x + R.at<double>(0, 1) * y + R.at<double>(0, 2) + 0.5,
                      R.at<double>(1, 0) * x + R.at<double>(1, 1) * y + R.at<double>(1, 2) + 0.5};
      }
      if (U1(rng) > 0) {
        const double sigma = 1.0 + (U1(rng) + 1.0) / 2.0;
        cv::GaussianBlur(a.bgr, a.bgr, cv::Size(0, 0), sigma);
      }
      const double gain = 1.0 + 0.4 * U1(rng);
      std::vector<cv::Mat> ch;
      cv::split(a.bgr, ch);
      for (auto& c : ch) c.convertTo(c, -1, gain * (1.0 + 0.1 * U1(rng)), 0.0);
      cv::merge(ch, a.bgr);
      if (opt.spoon > 0 && (U1(rng) + 1.0) / 2.0 < opt.spoon)
        draw_spoon(a.bgr, spoon_face(vision::to_image_frame(a.truth)), rng);
      a.open = src.open;
      a.ratio = src.ratio;  // a turn keeps the lips' proportions
      samples.push_back(std::move(a));
    }
  }
}

std::vector<Sample> load_crops(const TrainOptions& opt, const AlignModel& m, std::mt19937& rng,
                               TrainSummary& sum, const Log& log) {
  // 1. Crops (and mirrors) of every face with 68 points and colour.
  std::vector<Sample> samples;
  for (const auto& dir : opt.datasets) {
    const Dataset ds = load_dataset(dir);
    int taken = 0;
    const std::size_t n = ds.faces.size();
    const std::size_t want =
        opt.limit > 0 ? std::min<std::size_t>(n, static_cast<std::size_t>(opt.limit)) : n;
    for (std::size_t i = 0; i < want; ++i) {
      const FaceSample& f = ds.faces[want == n ? i : i * n / want];
      if (!f.landmarks) continue;
      if (opt.folds >= 2 && fold_of(f, opt.folds) == opt.skip_fold) continue;
      std::string why;
      const cv::Mat img = io::try_load_image_bgr(f.image.string(), why);
      if (img.empty()) {
        sum.skipped.push_back(f.image.string() + ": " + why);
        continue;
      }
      if (is_grayscale(img)) {
        sum.skipped.push_back(f.image.string() + ": grayscale");
        continue;
      }
      if (const std::string bad = face_annotation_problem(f, img.size()); !bad.empty()) {
        sum.skipped.push_back(f.image.string() + " face " + f.id + ": " + bad);
        continue;
      }
      const CropTransform t = crop_window(f.face_box, img.size(), opt.crop);
      Sample s;
      try {
        s.bgr = render_crop(img, t, opt.crop);
      } catch (const cv::Exception& e) {
        sum.skipped.push_back(f.image.string() + " face " + f.id +
                              ": cannot cut its crop: " + e.what());
        continue;
      }
      for (std::size_t k = 0; k < 68; ++k) {
        const cv::Point2f q = t.apply((*f.landmarks)[k]);
        s.truth[k] = {q.x + 0.5, q.y + 0.5};
      }
      if (f.mouth_open) s.open = *f.mouth_open ? 1 : 0;
      // The opening regressor learns from people's annotations only (not from points a
      // program gave, as the mouth-open set's).
      if (f.landmark_source == LandmarkSource::human) s.ratio = vision::derive(s.truth).gap_ratio;
      samples.push_back(std::move(s));
      ++taken;
      if (opt.mirror) {
        Sample r;
        cv::flip(samples.back().bgr, r.bgr, 1);
        for (std::size_t k = 0; k < 68; ++k) {
          const PointF p = samples.back().truth[static_cast<std::size_t>(kMirror68[k])];
          r.truth[k] = {r.bgr.cols - p.x, p.y};
        }
        r.open = samples.back().open;
        r.ratio = samples.back().ratio;
        samples.push_back(std::move(r));
      }
      const std::size_t originals = opt.mirror ? 2 : 1;
      const std::size_t first = samples.size() - originals, last = samples.size();
      add_augmented_copies(opt, rng, samples, first, last);
    }
    sum.faces += taken;
    log(ds.name + ": " + std::to_string(taken) + " faces");
  }
  if (sum.faces < 20)
    throw ConfigError("train: only " + std::to_string(sum.faces) +
                      " colour faces with 68 points in the given folders (need >= 20)");
  sum.samples = static_cast<int>(samples.size());
  for (Sample& s : samples) {
    s.iod = std::max(1.0, std::hypot(s.truth[45].x - s.truth[36].x, s.truth[45].y - s.truth[36].y));
    s.truth_window = m.window_of(s.truth);
  }
  return samples;
}

void fit_mean_shape(const std::vector<Sample>& samples, AlignModel& m) {
  // 2. Mean shape in window units.
  for (const Sample& s : samples)
    for (std::size_t k = 0; k < 68; ++k) {
      m.mean_shape[k].x += (s.truth[k].x - s.truth_window.cx) / s.truth_window.side;
      m.mean_shape[k].y += (s.truth[k].y - s.truth_window.cy) / s.truth_window.side;
    }
  for (PointF& p : m.mean_shape)
    p.x /= static_cast<double>(samples.size()), p.y /= static_cast<double>(samples.size());
}

void add_drawn_faces(const TrainOptions& opt, const AlignModel& m, std::mt19937& rng,
                     std::vector<Sample>& samples, const Log& log) {
  // 2b. Drawn faces, labelled by drawn_face_points.
  {
    std::uniform_real_distribution<double> U0(0.0, 1.0);
    for (int k = 0; k < opt.synthetic; ++k) {
      io::SyntheticFaceParams p;
      p.face_width_px = 110 + 250 * U0(rng);
      p.centre_x_px = 320 + (U0(rng) - 0.5) * 200;
      p.centre_y_px = 240 + (U0(rng) - 0.5) * 120;
      p.tilt_deg = (U0(rng) - 0.5) * 70;
      p.pitch_deg = -20 + 55 * U0(rng);
      p.mouth_open = U0(rng) < 0.5 ? 0.0 : U0(rng);
      p.brightness = 0.55 + 0.8 * U0(rng);
      p.skin = {static_cast<std::uint8_t>(120 + 80 * U0(rng)),
                static_cast<std::uint8_t>(75 + 50 * U0(rng)),
                static_cast<std::uint8_t>(50 + 40 * U0(rng))};
      p.draw_hair = U0(rng) < 0.5;
      p.draw_eyes = U0(rng) < 0.9;
      const io::Rgb8 bg{static_cast<std::uint8_t>(255 * U0(rng)),
                        static_cast<std::uint8_t>(255 * U0(rng)),
                        static_cast<std::uint8_t>(255 * U0(rng))};
      io::SyntheticFace f =
          io::render_synthetic_face(p, cv::Size(opt.crop.out_width, opt.crop.out_height), bg);
      const auto& t = f.truth;
      Sample s;
      s.bgr = std::move(f.bgr);
      s.truth = drawn_face_points(m.mean_shape, t);
      s.open = t.mouth_open ? 1 : 0;
      s.ratio = t.opening_ratio;
      s.drawn = true;
      s.iod =
          std::max(1.0, std::hypot(s.truth[45].x - s.truth[36].x, s.truth[45].y - s.truth[36].y));
      s.truth_window = m.window_of(s.truth);
      samples.push_back(std::move(s));
    }
    if (opt.synthetic > 0) log("drawn faces: " + std::to_string(opt.synthetic));
  }
}

// A start's offset from the true window, in units of its side.
struct Off {
  double ox, oy, sr;
};

std::vector<Off> skin_offsets(const std::vector<Sample>& samples, vision::Detector& det,
                              AlignModel& m, const Log& log) {
  // 3. Where the skin rectangle lands: the robust skin pipeline, alignment off.
  std::vector<double> dxs, dys, lss;
  std::vector<std::array<double, 5>> raw;  // dx, dy, ls, h/w
  for (const Sample& s : samples) {
    const auto& r = det.detect(view_of(s.bgr));
    if (r.coarse_face.empty()) continue;
    const auto& c = r.coarse_face;
    const double dx = (s.truth_window.cx - (c.x + c.width / 2.0)) / c.width;
    const double dy = (s.truth_window.cy - (c.y + c.height / 2.0)) / c.height;
    const double ls = std::log(s.truth_window.side / c.width);
    if (std::abs(dx) > 0.6 || std::abs(dy) > 0.6 || std::abs(ls) > 1.2) continue;  // off the face
    dxs.push_back(dx);
    dys.push_back(dy);
    lss.push_back(ls);
    raw.push_back({dx, dy, ls, static_cast<double>(c.height) / c.width, 0});
  }
  if (raw.size() < 10) throw ConfigError("train: the skin rectangle lands on too few faces");
  m.init_dx = median(dxs);
  m.init_dy = median(dys);
  m.init_side = std::exp(median(lss));
  std::vector<Off> offs;
  for (const auto& q : raw)
    offs.push_back({(q[0] - m.init_dx) * std::exp(-q[2]),
                    q[3] * (q[1] - m.init_dy) * std::exp(-q[2]),
                    std::exp(std::log(m.init_side) - q[2])});
  log("skin rectangle on " + std::to_string(raw.size()) + "/" + std::to_string(samples.size()) +
      " crops: init dx " + std::to_string(m.init_dx) + " dy " + std::to_string(m.init_dy) +
      " side " + std::to_string(m.init_side));
  return offs;
}

std::vector<Start> make_starts(const TrainOptions& opt, const std::vector<Sample>& samples,
                               const std::vector<Off>& offs, const AlignModel& m, std::mt19937& rng,
                               TrainSummary& sum) {
  // 4. Starting shapes: observed skin-rectangle offsets (jittered) and a share of wider ones.
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::uniform_int_distribution<std::size_t> pick(0, offs.size() - 1);
  std::vector<Start> starts;
  for (std::size_t i = 0; i < samples.size(); ++i)
    for (int k = 0; k < opt.starts; ++k) {
      const Window& t = samples[i].truth_window;
      Off o = offs[pick(rng)];
      if (k % 3 == 2) o = {0.25 * U(rng), 0.25 * U(rng), std::exp(0.35 * U(rng))};
      o.ox += 0.03 * U(rng);
      o.oy += 0.03 * U(rng);
      const Window w{t.cx - o.ox * t.side, t.cy - o.oy * t.side, t.side * o.sr};
      starts.push_back({i, vision::place_mean_shape(m, w), w});
    }
  sum.starts = static_cast<int>(starts.size());
  return starts;
}

void refine_starts(const TrainOptions& opt, const std::vector<Sample>& samples,
                   std::vector<Start>& starts, const AlignModel& m, const Log& log) {
  if (opt.refine_passes == 0) return;
  vision::AlignScratch scratch;
  scratch.reserve(m);
  int refined = 0;
  for (Start& s : starts) {
    const vision::RgbView v = view_of(samples[s.sample].bgr);
    double score = vision::face_score(v, m, s.shape, scratch);
    if (!std::isfinite(score)) continue;
    refined += vision::refine_alignment(v, m, opt.refine_passes, scratch, s.shape, score) > 0;
  }
  log("refine: " + std::to_string(refined) + " of " + std::to_string(starts.size()) +
      " starts refined");
}

// The 20 lip points' mean error / IOD (training figure).
double lip_error(const Shape68& s, const Sample& t) {
  double e = 0;
  for (int k = vision::kLipFirst; k < vision::kLipFirst + vision::kLipPoints; ++k)
    e += std::hypot(s[k].x - t.truth[k].x, s[k].y - t.truth[k].y);
  return e / vision::kLipPoints / t.iod;
}

// How many times a training mouth counts with an open-mouth weight (TrainOptions::
// lip_open_weight, opening_open_weight): lip_copies() of its true ratio, known only with human
// points or drawn; a drawn face's once.
int open_copies(const Sample& s, int weight) noexcept {
  return s.drawn ? 1 : lip_copies(s.ratio, weight);
}

// The lip trees (dlib's trainer) on the windows the starts' own points give: m.lips and
// m.lip_mean.
void fit_lip_trees(const TrainOptions& opt, const std::vector<Sample>& samples,
                   const std::vector<Start>& starts, AlignModel& m, TrainSummary& sum,
                   const Log& log) {
  m.lip_scale = opt.lip_scale;
  const GreyImages images = grey_images(samples);
  std::vector<std::vector<dlib::full_object_detection>> objects(samples.size());
  std::vector<int> taken(samples.size(), 0);
  int used = 0, weighted = 0;
  for (const Start& s : starts) {
    const Sample& smp = samples[s.sample];
    // Starts that did not find the face are not what the lip trees will see.
    if (taken[s.sample] >= opt.tree_starts || key_error(s.shape, smp) > 0.3) continue;
    // Points a program gave (ratio unknown, not drawn): only when asked for.
    if (!opt.lip_machine_points && !smp.drawn && !std::isfinite(smp.ratio)) continue;
    const Window w = vision::lip_window(m, s.shape);
    if (!(std::isfinite(w.side) && w.side >= 4.0)) continue;
    ++taken[s.sample];
    ++used;
    std::vector<dlib::point> parts;
    for (int k = vision::kLipFirst; k < vision::kLipFirst + vision::kLipPoints; ++k)
      parts.emplace_back(std::lround(smp.truth[k].x - 0.5), std::lround(smp.truth[k].y - 0.5));
    // A wide-open mouth counts several times (each copy gets its own dlib starts).
    const int copies = open_copies(smp, opt.lip_open_weight);
    for (int c = 0; c < copies; ++c) objects[s.sample].emplace_back(dlib_square(w), parts);
    weighted += copies;
  }
  if (used < 20) throw ConfigError("train: fewer than 20 aligned mouths for the lip trees");
  sum.lip_mouths = used;
  sum.lip_mouths_weighted = weighted;
  log("lip trees: " + std::to_string(opt.lip_levels) + " levels x " +
      std::to_string(opt.lip_trees) + " trees on " + std::to_string(used) + " mouths (" +
      std::to_string(weighted) + " with the open-mouth weight)");
  dlib::shape_predictor_trainer tr =
      tree_trainer(opt, opt.lip_levels, opt.lip_trees, opt.lip_oversampling);
  lips_from_dlib(tr.train(images, objects), m);
}

// 6d. The lip trees (AlignModel::lips), trained (or a refitted model's, kept), then every
// start's lips from them (the open score, the opening regressor and the opening trees are
// trained on those).
void train_lips(const TrainOptions& opt, const std::vector<Sample>& samples,
                std::vector<Start>& starts, AlignModel& m, TrainSummary& sum, const Log& log) {
  if (!opt.refit_open.empty() && !opt.refit_lips) {
    log("lip trees: the refitted model's " + std::to_string(m.lips.size()) + " levels kept");
  } else {
    m.lips.clear();
    if (opt.lip_levels == 0) return;
    fit_lip_trees(opt, samples, starts, m, sum, log);
  }
  compress_trees<vision::kLipPoints>(m.lips, opt.lip_leaf_components, "lip trees", log);
  vision::AlignScratch scratch;
  scratch.reserve(m);
  std::vector<double> before, after;
  for (Start& s : starts) {
    const Sample& smp = samples[s.sample];
    const bool counted = key_error(s.shape, smp) <= 0.3;
    if (counted) before.push_back(lip_error(s.shape, smp));
    (void)vision::lip_fit(view_of(smp.bgr), m, scratch, s.shape);  // unchanged on failure
    if (counted) after.push_back(lip_error(s.shape, smp));
  }
  sum.lip_error_before = median(before);
  sum.lip_error_after = median(after);
  log("lip trees: median lip point error " + std::to_string(sum.lip_error_before) + " -> " +
      std::to_string(sum.lip_error_after) + " IOD (training)");
}

void train_open_score(const TrainOptions& opt, const std::vector<Sample>& samples,
                      const std::vector<Start>& starts, AlignModel& m, TrainSummary& sum,
                      const Log& log) {
  vision::AlignScratch scratch;
  std::vector<float> buf;
  // 7. Open score on the aligned mouths of crops with an open / closed label.
  m.open_shape = opt.open_shape ? 1 : 0;
  m.opening_spec = {opt.opening_patch, 4, 9};
  m.opening_scale = opt.opening_scale;
  scratch.reserve(m);
  cv::Mat OX, OY, RX;
  std::vector<double> ratio_truth, ratio_points;
  std::vector<const Start*> ratio_starts;
  std::vector<float> obuf;
  for (const Start& s : starts) {
    const Sample& smp = samples[s.sample];
    if ((smp.open < 0 && !std::isfinite(smp.ratio)) || key_error(s.shape, smp) > 0.3) continue;
    if (smp.open >= 0) {
      buf.resize(static_cast<std::size_t>(vision::open_input_length(m)));
      if (vision::open_descriptor(view_of(smp.bgr), m, s.shape, scratch, buf)) {
        push_row(buf, OX);
        OY.push_back(cv::Mat(1, 1, CV_64F, cv::Scalar(smp.open ? 1.0 : -1.0)));
      }
    }
    if (opt.opening && std::isfinite(smp.ratio)) {
      obuf.resize(static_cast<std::size_t>(vision::opening_input_length(m)));
      if (vision::opening_descriptor(view_of(smp.bgr), m, s.shape, scratch, obuf)) {
        // A wide-open mouth counts several times, as in the lip trees.
        const int copies = open_copies(smp, opt.opening_open_weight);
        const double points = vision::derive(s.shape).gap_ratio;
        for (int c = 0; c < copies; ++c) {
          push_row(obuf, RX);
          ratio_truth.push_back(smp.ratio);
          ratio_points.push_back(points);
          ratio_starts.push_back(&s);
        }
      }
    }
  }
  train_opening(opt, RX, ratio_truth, ratio_points, m, sum, log);
  train_opening_trees(opt, samples, ratio_starts, ratio_truth, m, sum, log);
  sum.open_samples = OX.rows;
  if (OX.rows < 20) throw ConfigError("train: fewer than 20 labelled open/closed mouths");
  m.open = to_map(ridge(OX, OY, opt.ridge));
  {
    // Threshold: the best training accuracy.
    std::vector<std::pair<double, int>> sc;
    for (int r = 0; r < OX.rows; ++r) {
      double v = 0;
      for (int c = 0; c < OX.cols; ++c)
        v += OX.at<double>(r, c) * m.open.w[static_cast<std::size_t>(c)];
      sc.push_back({v, OY.at<double>(r, 0) > 0 ? 1 : 0});
    }
    std::sort(sc.begin(), sc.end());
    int open_total = 0;
    for (auto& p : sc) open_total += p.second;
    int best = -1, closed_below = 0, open_below = 0;
    double thr = 0;
    for (std::size_t i = 0; i <= sc.size(); ++i) {
      const int correct = closed_below + (open_total - open_below);
      if (correct > best) {
        best = correct;
        thr = i == 0 ? sc[0].first - 1e-6 : sc[i - 1].first;
      }
      if (i < sc.size()) (sc[i].second ? open_below : closed_below)++;
    }
    m.open_threshold = thr;
    sum.open_train_accuracy = static_cast<double>(best) / static_cast<double>(sc.size());
  }
  log("open score: " + std::to_string(sum.open_samples) + " mouths, training accuracy " +
      std::to_string(sum.open_train_accuracy));
}

}  // namespace

AlignModel train_alignment(const TrainOptions& opt, TrainSummary& sum,
                           const std::function<void(const std::string&)>& log) {
  check_train_options(opt);
  // The model whose open score is refitted: read first, so a bad file fails before any work.
  std::optional<AlignModel> refit;
  if (!opt.refit_open.empty()) refit = io::read_align_model(opt.refit_open);
  std::mt19937 rng(opt.seed);
  AlignModel m;
  set_layout(opt, refit, m);
  std::vector<Sample> samples = load_crops(opt, m, rng, sum, log);
  fit_mean_shape(samples, m);
  add_drawn_faces(opt, m, rng, samples, log);
  vision::DetectorConfig dc = vision::DetectorConfig::defaults();
  dc.learned_alignment = false;
  dc.face_candidates = 1;
  vision::Detector det(dc);
  const std::vector<Off> offs = skin_offsets(samples, det, m, log);
  std::vector<Start> starts = make_starts(opt, samples, offs, m, rng, sum);
  std::vector<Shape68> global_shapes(starts.size());  // after the global stages: face score

  if (refit) {
    align_starts_with(opt, std::move(*refit), samples, starts, m, sum, log);
    if (opt.refit_face) {
      // The face score reads each start after the global stages and the trees, as in a full
      // training.
      vision::AlignScratch scratch;
      scratch.reserve(m);
      for (std::size_t j = 0; j < starts.size(); ++j)
        if (!vision::align(view_of(samples[starts[j].sample].bgr), m, starts[j].window, scratch,
                           global_shapes[j]))
          global_shapes[j] = vision::place_mean_shape(m, starts[j].window);
      train_face_score(opt, samples, starts, global_shapes, det, rng, m, sum, log);
    }
  } else {
    train_cascade(opt, samples, starts, global_shapes, m, sum, log);
    train_face_score(opt, samples, starts, global_shapes, det, rng, m, sum, log);
  }

  // 6b. The scan gates, on the stages and trees as they now are (a refit may keep its own).
  if (!refit || opt.refit_gates) train_scan_gates(opt, samples, m, sum, log);

  // 6c. Each start's points refined as the detector refines a found face's.
  refine_starts(opt, samples, starts, m, log);
  // 6d. The lip trees, on the refined points.
  train_lips(opt, samples, starts, m, sum, log);
  // 7. The open score and the opening regressor.
  train_open_score(opt, samples, starts, m, sum, log);
  return m;
}

}  // namespace mealassist::eval
