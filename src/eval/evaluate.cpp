#include "mealassist/eval/evaluate.hpp"

#include <algorithm>
#include <chrono>
#include <map>
#include <new>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "mealassist/common/error.hpp"
#include "mealassist/eval/spoon.hpp"
#include "mealassist/io/image_file.hpp"
#include "mealassist/vision/detector.hpp"

namespace fs = std::filesystem;

namespace mealassist::eval {

const std::vector<std::string>& default_face_free_names() {
  // OpenCV 4.6 samples/data (Debian opencv-doc), colour photos looked at one by one: no
  // human face, real or drawn. Left out: graf1/graf3 and HappyFish (drawn faces),
  // Blender_Suzanne (a face model), basketball1/2 and messi5 (people), blox and other grey
  // or synthetic pictures.
  static const std::vector<std::string> kNames = {
      "fruits.jpg",     "building.jpg",     "home.jpg",         "baboon.jpg",
      "apple.jpg",      "orange.jpg",       "board.jpg",        "smarties.png",
      "stuff.jpg",      "starry_night.jpg", "aero1.jpg",        "aero3.jpg",
      "leuvenA.jpg",    "leuvenB.jpg",      "butterfly.jpg",    "squirrel_cls.jpg",
      "chicky_512.png", "rubberwhale1.png", "ela_original.jpg", "licenseplate_motion.jpg"};
  return kNames;
}

namespace {

bool has_own_annotations(const fs::path& dir) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file(ec)) continue;
    const auto ext = e.path().extension().string();
    if (ext == ".pts" || ext == ".xml" || ext == ".csv" || e.path().filename() == "SOURCE.txt")
      return true;
  }
  return false;
}

std::vector<const FaceSample*> take_evenly(const std::vector<FaceSample>& faces, int limit) {
  std::vector<const FaceSample*> out;
  const size_t n = faces.size();
  if (limit <= 0 || static_cast<size_t>(limit) >= n) {
    for (const auto& f : faces) out.push_back(&f);
    return out;
  }
  for (int i = 0; i < limit; ++i)
    out.push_back(&faces[static_cast<size_t>(i) * n / static_cast<size_t>(limit)]);
  return out;
}

std::string light_bin(double r) {
  return r < 90 ? "light dark" : r < 160 ? "light normal" : "light bright";
}

double median_red(const cv::Mat& bgr, const cv::Rect2f& box) {
  // The middle half of the box (cheeks, nose, mouth), inside the image.
  cv::Rect r(static_cast<int>(box.x + box.width * 0.25f),
             static_cast<int>(box.y + box.height * 0.25f), static_cast<int>(box.width * 0.5f),
             static_cast<int>(box.height * 0.5f));
  r &= cv::Rect(0, 0, bgr.cols, bgr.rows);
  if (r.area() == 0) return 0.0;
  std::vector<int> hist(256, 0);
  for (int y = r.y; y < r.br().y; ++y) {
    const auto* row = bgr.ptr<cv::Vec3b>(y);
    for (int x = r.x; x < r.br().x; ++x) ++hist[row[x][2]];
  }
  const int half = r.area() / 2;
  int acc = 0;
  for (int v = 0; v < 256; ++v) {
    acc += hist[v];
    if (acc > half) return v;
  }
  return 255.0;
}

// The thesis's skin rule (SPEC 4.1) on one pixel, from the vision module's SkinRule numbers
// (in double arithmetic; the detector's integer form agrees to 1/10000).
bool thesis_skin(const cv::Vec3b& p, const vision::SkinRule& k) {
  const int B = p[0], G = p[1], R = p[2], S = R + G + B;
  if (S == 0) return false;
  const double r = double(R) / S, g = double(G) / S, b = double(B) / S;
  return R < k.r_max && G < k.g_max && B < k.b_max && R - G > k.rg_min && R - k.rb_factor * B > 0 &&
         G - B > k.gb_min && r > k.r_lo && r < k.r_hi && g > k.g_lo && g < k.g_hi && b > k.b_lo &&
         b < k.b_hi;
}

double skin_share(const cv::Mat& bgr, const cv::Rect2f& box) {
  static const vision::SkinRule kRule = vision::DetectorConfig::thesis().skin;
  const cv::Rect r = cv::Rect(box) & cv::Rect(0, 0, bgr.cols, bgr.rows);
  if (r.area() == 0) return 0.0;
  int n = 0;
  for (int y = r.y; y < r.br().y; ++y) {
    const auto* row = bgr.ptr<cv::Vec3b>(y);
    for (int x = r.x; x < r.br().x; ++x) n += thesis_skin(row[x], kRule);
  }
  return static_cast<double>(n) / r.area();
}

int nostril_darkness(const cv::Mat& bgr, const FacePoints& f) {
  const int rad = std::max(2, static_cast<int>(std::lround(0.04 * f.iod_px)));
  int worst = 0;
  for (const cv::Point2f q : {f.nostril_left, f.nostril_right}) {
    int m = 255;
    const int cx = static_cast<int>(std::lround(q.x)), cy = static_cast<int>(std::lround(q.y));
    for (int y = std::max(0, cy - rad); y <= std::min(bgr.rows - 1, cy + rad); ++y)
      for (int x = std::max(0, cx - rad); x <= std::min(bgr.cols - 1, cx + rad); ++x)
        m = std::min<int>(m, bgr.at<cv::Vec3b>(y, x)[2]);
    worst = std::max(worst, m);
  }
  return worst;
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// Decoded photos, kept while consecutive faces share them (300-W ships one copy per face,
// hard-linked: compare by canonical path and by file identity).
class ImageCache {
 public:
  const cv::Mat* get(const fs::path& p, std::string& error) {
    std::error_code ec;
    const fs::path key = fs::weakly_canonical(p, ec);
    if (loaded_ && key == key_) {
      if (image_.empty()) error = error_;
      return image_.empty() ? nullptr : &image_;
    }
    key_ = key;
    loaded_ = true;
    image_ = io::try_load_image(p.string(), error_);  // the checked loader: detect's
    if (image_.empty()) {
      error = error_;
      return nullptr;
    }
    if (image_.depth() != CV_8U)
      image_.convertTo(image_, CV_8U, image_.depth() == CV_16U ? 1.0 / 256 : 1.0);
    if (image_.channels() == 4) cv::cvtColor(image_, image_, cv::COLOR_BGRA2BGR);
    gray_ = is_grayscale(image_);
    if (image_.channels() == 1) cv::cvtColor(image_, image_, cv::COLOR_GRAY2BGR);
    return &image_;
  }
  bool gray() const { return gray_; }

 private:
  fs::path key_;
  bool loaded_ = false;
  std::string error_;
  cv::Mat image_;
  bool gray_ = false;
};

// The face's truth in crop pixels, its pose, light and skin measures, and its conditions.
void describe_face(const FaceSample& s, const cv::Mat& crop, FaceRecord& rec) {
  rec.truth.face_box = rec.crop.apply(s.face_box);
  rec.truth.open = s.mouth_open;
  rec.open_from_label = s.mouth_open_from_label;
  rec.landmark_source = s.landmark_source;
  if (s.landmarks) {
    Landmarks68 lm;
    for (size_t i = 0; i < 68; ++i) lm[i] = rec.crop.apply((*s.landmarks)[i]);
    rec.landmarks = lm;
    rec.truth.points = derive_points(lm);
    rec.pose = head_pose(lm);
  }
  rec.face_red_median = median_red(crop, rec.truth.face_box);
  rec.thesis_skin_share = skin_share(crop, rec.truth.face_box);
  if (rec.truth.points) rec.nostril_min_red = nostril_darkness(crop, *rec.truth.points);
  if (rec.truth.open) rec.conditions.push_back(*rec.truth.open ? "mouth open" : "mouth closed");
  if (rec.pose) {
    rec.conditions.emplace_back(yaw_bin(rec.pose->yaw_index));
    rec.conditions.emplace_back(pitch_bin(rec.pose->pitch_index));
    rec.conditions.emplace_back(roll_bin(rec.pose->roll_deg));
  }
  rec.conditions.push_back(light_bin(rec.face_red_median));
  rec.conditions.emplace_back(rec.thesis_skin_share < 0.2 ? "thesis skin < 20 % of face"
                                                          : "thesis skin >= 20 % of face");
  if (!rec.subset.empty()) rec.conditions.push_back("subset " + rec.subset);
  if (rec.crop.outside_frac > 0.05) rec.conditions.emplace_back("padded > 5%");
}

void run_methods(const cv::Mat& crop, std::vector<std::unique_ptr<Method>>& methods,
                 FaceRecord& rec) {
  const cv::Point2f target(rec.truth.face_box.x + rec.truth.face_box.width / 2,
                           rec.truth.face_box.y + rec.truth.face_box.height / 2);
  for (size_t m = 0; m < methods.size(); ++m) {
    const auto t0 = std::chrono::steady_clock::now();
    MethodOutput out = methods[m]->run(crop, target);
    out.time_ms = ms_since(t0);
    rec.scores.push_back(score(out, rec.truth, methods[m]->has_open()));
    rec.outputs.push_back(std::move(out));
  }
}

// Crops one face, runs every method on it and appends its record to fr (or names why it is
// left out).
void evaluate_face(const FaceSample& s, const EvalOptions& opt,
                   std::vector<std::unique_ptr<Method>>& methods, ImageCache& cache,
                   std::map<std::string, bool>& gray_images, FolderRun& fr) {
  std::string err;
  const cv::Mat* img = cache.get(s.image, err);
  const std::string rel_image = fs::relative(s.image, fr.dataset.root).generic_string();
  if (!img) {
    fr.unreadable.push_back({rel_image, err});
    return;
  }
  if (cache.gray()) {
    gray_images[fs::weakly_canonical(s.image).string()] = true;
    ++fr.grayscale_faces;
    return;
  }
  if (std::string bad = face_annotation_problem(s, img->size()); !bad.empty()) {
    fr.bad_faces.push_back({s.id, std::move(bad)});
    return;
  }
  FaceRecord rec;
  rec.id = s.id;
  rec.image = s.image;
  rec.subset = s.subset;
  rec.crop = crop_window(s.face_box, img->size(), opt.crop);
  cv::Mat crop;
  try {
    crop = render_crop(*img, rec.crop, opt.crop);
  } catch (const cv::Exception& e) {
    fr.bad_faces.push_back({s.id, std::string("cannot cut its crop: ") + e.what()});
    return;
  }
  describe_face(s, crop, rec);
  if (opt.spoon && rec.landmarks) {
    std::mt19937 rng(spoon_seed(s.id));
    if (draw_spoon(crop, spoon_face(*rec.landmarks), rng))
      rec.conditions.emplace_back("spoon drawn");
  }
  run_methods(crop, methods, rec);
  fr.faces.push_back(std::move(rec));
}

// Every method on every view of one face-free photo (or why the photo is left out).
void run_face_free(const fs::path& p, const EvalOptions& opt,
                   std::vector<std::unique_ptr<Method>>& methods, EvalRun& run) {
  std::string why;
  const cv::Mat img = io::try_load_image_bgr(p.string(), why);
  if (img.empty()) {
    run.face_free_problems.push_back({p.string(), why});
    return;
  }
  if (is_grayscale(img)) {
    run.face_free_problems.push_back({p.string(), "grayscale photo (left out)"});
    return;
  }
  const auto views = face_free_views(img.size(), opt.crop);
  for (size_t v = 0; v < views.size(); ++v) {
    const cv::Mat crop = render_crop(img, views[v], opt.crop);
    FaceFreeRecord r;
    r.image = p.filename().string();
    r.view = static_cast<int>(v);
    r.crop = views[v];
    for (auto& m : methods) {
      const auto t0 = std::chrono::steady_clock::now();
      const MethodOutput out = m->run(crop, cv::Point2f(320, 240));
      r.time_ms.push_back(ms_since(t0));
      r.faces.push_back(static_cast<int>(out.faces.size()));
    }
    run.face_free.push_back(std::move(r));
  }
}

}  // namespace

std::vector<fs::path> expand_dataset_dirs(const std::vector<fs::path>& dirs) {
  std::vector<fs::path> out;
  for (const auto& d : dirs) {
    std::error_code ec;
    if (!fs::is_directory(d, ec))
      throw IoError("dataset '" + d.string() + "' is not a readable folder");
    if (has_own_annotations(d)) {
      out.push_back(d);
      continue;
    }
    std::vector<fs::path> subs;
    for (const auto& e : fs::directory_iterator(d, ec))
      if (e.is_directory(ec) && has_own_annotations(e.path())) subs.push_back(e.path());
    std::sort(subs.begin(), subs.end());
    if (subs.size() >= 2)
      out.insert(out.end(), subs.begin(), subs.end());
    else
      out.push_back(d);
  }
  return out;
}

EvalRun run_evaluation(const std::vector<fs::path>& dirs, const EvalOptions& opt,
                       std::vector<std::unique_ptr<Method>>& methods,
                       const std::vector<bool>& is_vision, const ProgressFn& progress) {
  const auto t_run = std::chrono::steady_clock::now();
  EvalRun run;
  run.options = opt;
  for (size_t m = 0; m < methods.size(); ++m)
    run.methods.push_back({methods[m]->name(), methods[m]->has_nostrils(), methods[m]->has_open(),
                           m < is_vision.size() && is_vision[m]});

  for (const auto& dir : expand_dataset_dirs(dirs)) {
    const auto t_folder = std::chrono::steady_clock::now();
    FolderRun fr;
    fr.dataset = load_dataset(dir);
    if (opt.folds >= 2)
      std::erase_if(fr.dataset.faces,
                    [&](const FaceSample& f) { return fold_of(f, opt.folds) != opt.fold; });
    const auto faces = take_evenly(fr.dataset.faces, opt.limit);
    fr.considered = static_cast<int>(faces.size());
    ImageCache cache;
    std::map<std::string, bool> gray_images;
    int done = 0;
    for (const FaceSample* s : faces) {
      if (progress) progress(fr.dataset.name, done, fr.considered);
      ++done;
      // One face's failure (out of memory included) leaves that face out by name; the run goes on.
      try {
        evaluate_face(*s, opt, methods, cache, gray_images, fr);
      } catch (const std::bad_alloc&) {
        fr.bad_faces.push_back(
            {s->id, "not enough memory to evaluate it (image " + s->image.string() + ")"});
      } catch (const cv::Exception& e) {
        fr.bad_faces.push_back({s->id, "OpenCV failed on it (" + e.err + ")"});
      }
    }
    if (progress) progress(fr.dataset.name, fr.considered, fr.considered);
    fr.grayscale_images = static_cast<int>(gray_images.size());
    fr.seconds = ms_since(t_folder) / 1000.0;
    run.folders.push_back(std::move(fr));
  }

  int done = 0;
  const int total = static_cast<int>(opt.face_free.size());
  for (const auto& p : opt.face_free) {
    if (progress) progress("face-free", done, total);
    ++done;
    try {
      run_face_free(p, opt, methods, run);
    } catch (const std::bad_alloc&) {
      run.face_free_problems.push_back({p.string(), "not enough memory to test it (left out)"});
    } catch (const cv::Exception& e) {
      run.face_free_problems.push_back({p.string(), "OpenCV failed on it (" + e.err + ")"});
    }
  }
  if (progress && total > 0) progress("face-free", total, total);
  run.seconds = ms_since(t_run) / 1000.0;
  return run;
}

}  // namespace mealassist::eval
