#include "mealassist/eval/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>

#include "mealassist/common/error.hpp"
#include "mealassist/common/text.hpp"
#include "mealassist/io/image_file.hpp"

namespace fs = std::filesystem;

namespace mealassist::eval {

// ---------------------------------------------------------------- summaries
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kNostrilTarget = 0.10, kMouthTarget = 0.15;
}  // namespace

double MethodSummary::found_rate() const {
  return faces ? static_cast<double>(found) / faces : kNaN;
}
double MethodSummary::nostril_within(double t) const {
  return fraction_within(nostril, with_points, t);
}
double MethodSummary::mouth_within(double t) const {
  return fraction_within(mouth, with_points, t);
}

LabelGapAgreement label_gap_agreement(const std::vector<const FaceRecord*>& faces) {
  std::vector<std::pair<double, bool>> v;  // gap ratio, human "open"
  for (const FaceRecord* f : faces)
    if (f->open_from_label && f->truth.open && f->landmarks)
      v.push_back({derive_points(*f->landmarks).mouth_open_ratio, *f->truth.open});
  LabelGapAgreement a;
  a.faces = static_cast<int>(v.size());
  if (v.empty()) return a;
  const auto agree = [&](double cut) {
    int n = 0;
    for (const auto& [r, open] : v) n += (r > cut) == open ? 1 : 0;
    return static_cast<double>(n) / static_cast<double>(v.size());
  };
  a.best_agreement = -1.0;
  for (int k = 0; k <= 50; ++k) {
    const double cut = k / 100.0, g = agree(cut);
    if (g > a.best_agreement) a.best_agreement = g, a.best_cut = cut;
  }
  a.agreement_at_default = agree(kMouthOpenRatio);
  int open = 0, below = 0;
  for (const auto& [r, o] : v)
    if (o) ++open, below += r <= kMouthOpenRatio ? 1 : 0;
  a.open_below_default = open > 0 ? static_cast<double>(below) / open : 0.0;
  return a;
}

MethodSummary summarise(const std::vector<const FaceRecord*>& faces, size_t m) {
  MethodSummary s;
  for (const FaceRecord* f : faces) {
    if (m >= f->scores.size()) continue;
    const Score& sc = f->scores[m];
    ++s.faces;
    if (sc.found) ++s.found;
    if (f->truth.points) {
      ++s.with_points;
      if (sc.nostril_err_iod) s.nostril.push_back(*sc.nostril_err_iod);
      if (sc.mouth_err_iod) s.mouth.push_back(*sc.mouth_err_iod);
    }
    if (f->truth.open && sc.open_pred) {
      s.open.add(*sc.open_pred, *f->truth.open);
      if (sc.found) s.open_when_found.add(*sc.open_pred, *f->truth.open);
    }
    s.time_ms.push_back(f->outputs[m].time_ms);
    ++s.reasons[f->outputs[m].reason];
    if (f->truth.points)
      s.opening.push_back({f->truth.points->mouth_open_ratio, sc.opening_pred.value_or(kNaN)});
    if (f->truth.points && sc.open_pred)
      s.answers.push_back({f->truth.points->mouth_open_ratio, *sc.open_pred});
  }
  return s;
}

namespace {
// One face's open / closed answer against the truth's ratio, the clear cases included.
void count_answer(OpeningSummary& o, double truth, bool said_open, double truth_cut) {
  ++o.faces;
  o.cut.add(said_open, truth > truth_cut);
  if (truth <= 0.10) ++o.clear_closed, o.clear_closed_called_open += said_open ? 1 : 0;
  if (truth >= 0.20) ++o.clear_open, o.clear_open_called_open += said_open ? 1 : 0;
}
}  // namespace

OpeningSummary summarise_opening(const MethodSummary& s, double cut, double truth_cut) {
  OpeningSummary o;
  std::vector<double> err;
  for (const auto& [truth, pred] : s.opening) {
    const bool measured = std::isfinite(pred);
    if (measured) {
      ++o.measured;
      err.push_back(std::abs(pred - truth));
    }
    count_answer(o, truth, measured && pred > cut, truth_cut);
  }
  o.median_err = quantile(err, 0.5);
  o.p90_err = quantile(err, 0.9);
  return o;
}

OpeningSummary summarise_answers(const MethodSummary& s, double truth_cut) {
  OpeningSummary o;
  for (const auto& [truth, said_open] : s.answers) {
    ++o.measured;
    count_answer(o, truth, said_open, truth_cut);
  }
  o.median_err = o.p90_err = kNaN;
  return o;
}

FaceFreeSummary summarise_face_free(const EvalRun& run, size_t m) {
  FaceFreeSummary s;
  std::set<std::string> images, hit;
  for (const auto& r : run.face_free) {
    if (m >= r.faces.size()) continue;
    ++s.views;
    images.insert(r.image);
    if (r.faces[m] > 0) {
      ++s.views_with_face;
      hit.insert(r.image);
    }
    s.time_ms.push_back(r.time_ms[m]);
  }
  s.images = static_cast<int>(images.size());
  s.images_with_face = static_cast<int>(hit.size());
  s.images_hit.assign(hit.begin(), hit.end());
  return s;
}

namespace {

std::vector<const FaceRecord*> all_faces(const FolderRun& f) {
  std::vector<const FaceRecord*> v;
  for (const auto& r : f.faces) v.push_back(&r);
  return v;
}

bool is_afw(const std::string& n) { return n.find("afw") != std::string::npos; }
bool is_mouth_set(const std::string& n) { return n.find("mouth_open") != std::string::npos; }

std::string pct(double v) {
  if (!std::isfinite(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.1f %%", v * 100.0);
  return b;
}
std::string num(double v, int prec = 3) {
  if (!std::isfinite(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}
std::string frac(int a, int b) { return std::to_string(a) + "/" + std::to_string(b); }
// "P % (a/b)", or "-" without a denominator.
std::string share(int a, int b) {
  return b > 0 ? pct(static_cast<double>(a) / b) + " (" + frac(a, b) + ")" : std::string("-");
}

}  // namespace

std::string format_seconds(double s) {
  if (!std::isfinite(s)) return "-";
  char b[32];
  if (s >= 9.95)
    std::snprintf(b, sizeof b, "%.0f s", s);
  else if (s >= 0.995)
    std::snprintf(b, sizeof b, "%.1f s", s);
  else
    std::snprintf(b, sizeof b, "%.2g s", s);
  return b;
}

const std::vector<std::string>& shipped_model_folders() {
  static const std::vector<std::string> v{"afw_300w", "helen_train_300w",
                                          "helen_mouth_open_fantopop",
                                          "lfpw_300w_sample_superviseddescent"};
  return v;
}

std::vector<TargetCheck> check_targets(const EvalRun& run, size_t m, double budget_ms) {
  std::vector<TargetCheck> out;
  const auto add = [&](std::string target, std::string folder, double value, double goal,
                       bool higher, std::string note) {
    TargetCheck t{std::move(target), std::move(folder), value, goal, higher, false,
                  std::move(note)};
    t.met = std::isfinite(value) && (higher ? value >= goal : value <= goal);
    out.push_back(std::move(t));
  };
  for (const auto& f : run.folders) {
    if (!is_afw(f.dataset.name) && !is_mouth_set(f.dataset.name)) continue;
    const MethodSummary s = summarise(all_faces(f), m);
    if (s.faces == 0) continue;
    const std::string ref =
        is_mouth_set(f.dataset.name) ? "truth = dlib's points (machine, not human)" : "";
    add("face found >= 95 %", f.dataset.name, s.found_rate(), 0.95, true, frac(s.found, s.faces));
    if (run.methods[m].has_nostrils && s.with_points > 0) {
      add("nostril midpoint <= 0.10 IOD on >= 90 %", f.dataset.name,
          s.nostril_within(kNostrilTarget), 0.90, true, ref);
      add("mouth centre <= 0.15 IOD on >= 90 %", f.dataset.name, s.mouth_within(kMouthTarget), 0.90,
          true, ref);
    }
    if (run.methods[m].has_open && s.open.total() > 0)
      add("open/closed accuracy >= 90 %", f.dataset.name, s.open.accuracy(), 0.90, true,
          is_mouth_set(f.dataset.name) ? "human labels" : "truth = 300-W inner-lip gap > 0.15");
    if (is_afw(f.dataset.name))
      add("median time per 640x480 frame <= " + num(budget_ms, 0) + " ms", f.dataset.name,
          quantile(s.time_ms, 0.5), budget_ms, false,
          "p95 " + num(quantile(s.time_ms, 0.95), 1) + " ms");
  }
  const FaceFreeSummary ff = summarise_face_free(run, m);
  if (ff.views > 0)
    add("false faces <= 5 % of face-free images", "face-free views",
        static_cast<double>(ff.views_with_face) / ff.views, 0.05, false,
        frac(ff.views_with_face, ff.views) + " views, " + frac(ff.images_with_face, ff.images) +
            " photos");
  return out;
}

// ---------------------------------------------------------------- document model
namespace {

struct Table {
  std::vector<std::string> head;
  std::vector<std::vector<std::string>> rows;
};
struct Block {
  enum Kind { heading, para, table, images, code } kind;
  int level = 2;
  std::string text;
  Table tab;
  std::vector<std::pair<std::string, std::string>> imgs;  // path, caption
};

class Doc {
 public:
  void h(int level, std::string t) {
    blocks_.push_back({Block::heading, level, std::move(t), {}, {}});
  }
  void p(std::string t) { blocks_.push_back({Block::para, 0, std::move(t), {}, {}}); }
  void code(std::string t) { blocks_.push_back({Block::code, 0, std::move(t), {}, {}}); }
  void table(Table t) { blocks_.push_back({Block::table, 0, {}, std::move(t), {}}); }
  void images(std::vector<std::pair<std::string, std::string>> v) {
    blocks_.push_back({Block::images, 0, {}, {}, std::move(v)});
  }

  std::string markdown() const {
    std::ostringstream o;
    for (const auto& b : blocks_) {
      switch (b.kind) {
        case Block::heading:
          o << std::string(static_cast<size_t>(b.level), '#') << ' ' << b.text << "\n\n";
          break;
        case Block::para:
          o << b.text << "\n\n";
          break;
        case Block::code:
          o << "```\n" << b.text << "\n```\n\n";
          break;
        case Block::table: {
          // Cells padded to their column's width: columns of figures right-aligned (as the
          // separator row says), the others left-aligned, so the plain text lines up too.
          std::vector<size_t> w(b.tab.head.size(), 3);
          std::vector<bool> right(b.tab.head.size(), true);
          right[0] = false;
          for (const auto& r : b.tab.rows)
            for (size_t i = 1; i < r.size() && i < right.size(); ++i)
              if (!r[i].empty() && r[i] != "-" &&
                  !std::isdigit(static_cast<unsigned char>(r[i][0])))
                right[i] = false;
          const auto grow = [&](const std::vector<std::string>& r) {
            for (size_t i = 0; i < r.size(); ++i) {
              if (i >= w.size()) w.push_back(3);
              w[i] = std::max(w[i], text_width(r[i]));
            }
          };
          grow(b.tab.head);
          for (const auto& r : b.tab.rows) grow(r);
          const auto row = [&](const std::vector<std::string>& r) {
            o << '|';
            for (size_t i = 0; i < r.size(); ++i) {
              const std::string pad(w[i] - text_width(r[i]), ' ');
              o << ' ' << (i < right.size() && right[i] ? pad + r[i] : r[i] + pad) << " |";
            }
            o << '\n';
          };
          row(b.tab.head);
          o << '|';
          for (size_t i = 0; i < b.tab.head.size(); ++i)
            o << (right[i] ? std::string(w[i] + 1, '-') + ":" : std::string(w[i] + 2, '-')) << '|';
          o << '\n';
          for (const auto& r : b.tab.rows) row(r);
          o << '\n';
          break;
        }
        case Block::images:
          for (const auto& [path, cap] : b.imgs) o << "![" << cap << "](" << path << ")\n";
          o << '\n';
          break;
      }
    }
    return o.str();
  }

  std::string html(const std::string& title) const {
    std::ostringstream o;
    o << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>" << esc(title)
      << "</title>\n<style>body{font-family:sans-serif;max-width:1200px;margin:2em auto;padding:0 "
         "1em}"
         "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:3px 8px;"
         "text-align:right}td:first-child,th:first-child{text-align:left}th{background:#eee}"
         ".g{display:flex;flex-wrap:wrap;gap:8px}.g figure{margin:0;width:320px}.g img{width:320px}"
         "figcaption{font-size:80%}pre{background:#f4f4f4;padding:8px;overflow-x:auto}</style></"
         "head><body>\n";
    for (const auto& b : blocks_) {
      switch (b.kind) {
        case Block::heading:
          o << "<h" << b.level << ">" << inline_md(b.text) << "</h" << b.level << ">\n";
          break;
        case Block::para:
          o << "<p>" << inline_md(b.text) << "</p>\n";
          break;
        case Block::code:
          o << "<pre>" << esc(b.text) << "</pre>\n";
          break;
        case Block::table: {
          o << "<table><tr>";
          for (const auto& c : b.tab.head) o << "<th>" << inline_md(c) << "</th>";
          o << "</tr>\n";
          for (const auto& r : b.tab.rows) {
            o << "<tr>";
            for (const auto& c : r) o << "<td>" << inline_md(c) << "</td>";
            o << "</tr>\n";
          }
          o << "</table>\n";
          break;
        }
        case Block::images:
          o << "<div class=\"g\">";
          for (const auto& [path, cap] : b.imgs)
            o << "<figure><a href=\"" << esc(path) << "\"><img src=\"" << esc(path) << "\" alt=\""
              << esc(cap) << "\"></a><figcaption>" << esc(cap) << "</figcaption></figure>";
          o << "</div>\n";
          break;
      }
    }
    o << "</body></html>\n";
    return o.str();
  }

 private:
  // Characters shown (UTF-8 code points), for padding.
  static size_t text_width(const std::string& s) {
    size_t n = 0;
    for (char c : s) n += (static_cast<unsigned char>(c) & 0xC0) != 0x80 ? 1 : 0;
    return n;
  }
  static std::string esc(const std::string& s) { return html_escape(s); }
  // `code` and **bold** only.
  static std::string inline_md(const std::string& s) {
    std::string e = esc(s), o;
    bool code = false, bold = false;
    for (size_t i = 0; i < e.size(); ++i) {
      if (e[i] == '`') {
        o += code ? "</code>" : "<code>";
        code = !code;
      } else if (!code && e[i] == '*' && i + 1 < e.size() && e[i + 1] == '*') {
        o += bold ? "</b>" : "<b>";
        bold = !bold;
        ++i;
      } else {
        o += e[i];
      }
    }
    if (code) o += "</code>";
    if (bold) o += "</b>";
    return o;
  }
  std::vector<Block> blocks_;
};

void write_file(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  if (!out) throw IoError("cannot write '" + p.string() + "'");
  out << text;
  if (!out) throw IoError("cannot write '" + p.string() + "'");
}

void write_image(const fs::path& p, const cv::Mat& img) {
  bool ok = false;
  try {
    ok = cv::imwrite(p.string(), img, {cv::IMWRITE_JPEG_QUALITY, 85});
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) throw IoError("cannot write '" + p.string() + "'");
}

std::string safe(std::string s) {
  for (auto& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
  return s;
}

const cv::Scalar kColours[] = {{40, 40, 220}, {0, 150, 0},   {200, 120, 0},
                               {160, 0, 160}, {0, 160, 200}, {90, 90, 90}};

// Cumulative error curve: share of faces (with truth points) whose error <= x, x in 0..0.5 IOD.
cv::Mat ced_plot(const std::string& title,
                 const std::vector<std::pair<std::string, MethodSummary>>& series, bool nostril,
                 double target) {
  const int W = 720, H = 450, L = 60, R = 180, T = 40, B = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const double xmax = 0.5;
  const auto px = [&](double x) {
    return L + static_cast<int>(std::lround(x / xmax * (W - L - R)));
  };
  const auto py = [&](double y) { return H - B - static_cast<int>(std::lround(y * (H - T - B))); };
  for (int i = 0; i <= 10; ++i) {
    const double y = i / 10.0, x = xmax * i / 10.0;
    cv::line(img, {L, py(y)}, {W - R, py(y)}, cv::Scalar(225, 225, 225));
    cv::line(img, {px(x), T}, {px(x), H - B}, cv::Scalar(225, 225, 225));
    cv::putText(img, num(y, 1), {L - 34, py(y) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0));
    cv::putText(img, num(x, 2), {px(x) - 14, H - B + 16}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0));
  }
  cv::rectangle(img, {L, T}, {W - R, H - B}, cv::Scalar(0, 0, 0));
  cv::line(img, {px(target), T}, {px(target), H - B}, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::line(img, {L, py(0.9)}, {W - R, py(0.9)}, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, title, {L, T - 14}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  cv::putText(
      img,
      std::string(nostril ? "nostril midpoint" : "mouth centre") + " error / inter-ocular distance",
      {L + 80, H - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  int k = 0;
  for (const auto& [name, s] : series) {
    const auto& errs = nostril ? s.nostril : s.mouth;
    if (s.with_points == 0) continue;
    const cv::Scalar c = kColours[k % 6];
    std::vector<cv::Point> poly;
    for (int i = 0; i <= 200; ++i) {
      const double x = xmax * i / 200.0;
      poly.emplace_back(px(x), py(fraction_within(errs, s.with_points, x)));
    }
    cv::polylines(img, poly, false, c, 2, cv::LINE_AA);
    cv::line(img, {W - R + 12, T + 14 + 20 * k}, {W - R + 36, T + 14 + 20 * k}, c, 2, cv::LINE_AA);
    cv::putText(img, name, {W - R + 42, T + 18 + 20 * k}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    ++k;
  }
  return img;
}

void cross(cv::Mat& img, cv::Point2f p, const cv::Scalar& c, int r = 6) {
  cv::line(img, p + cv::Point2f(-float(r), 0), p + cv::Point2f(float(r), 0), c, 2, cv::LINE_AA);
  cv::line(img, p + cv::Point2f(0, -float(r)), p + cv::Point2f(0, float(r)), c, 2, cv::LINE_AA);
}

cv::Mat draw_case(const cv::Mat& crop, const FaceRecord& f, size_t m, const std::string& method) {
  cv::Mat img = crop.clone();
  const cv::Scalar green(0, 200, 0), red(0, 0, 255), orange(0, 140, 255);
  cv::rectangle(img, f.truth.face_box, green, 1, cv::LINE_AA);
  if (f.truth.points) {
    cv::circle(img, f.truth.points->nostril_left, 3, green, -1, cv::LINE_AA);
    cv::circle(img, f.truth.points->nostril_right, 3, green, -1, cv::LINE_AA);
    cross(img, f.truth.points->nostril_mid, green);
    cross(img, f.truth.points->mouth_centre, green, 9);
  }
  const MethodOutput& o = f.outputs[m];
  if (o.face) cv::rectangle(img, *o.face, red, 2, cv::LINE_AA);
  if (o.mouth_search) {
    cv::Point2f c[4];
    o.mouth_search->points(c);
    for (int i = 0; i < 4; ++i) cv::line(img, c[i], c[(i + 1) % 4], orange, 1, cv::LINE_AA);
  }
  if (o.nostril_left) cv::circle(img, *o.nostril_left, 4, red, 2, cv::LINE_AA);
  if (o.nostril_right) cv::circle(img, *o.nostril_right, 4, red, 2, cv::LINE_AA);
  if (o.mouth) cross(img, *o.mouth, red, 9);
  cv::Mat out(img.rows + 62, img.cols, CV_8UC3, cv::Scalar(255, 255, 255));
  img.copyTo(out(cv::Rect(0, 0, img.cols, img.rows)));
  const Score& s = f.scores[m];
  const std::string l1 =
      f.id + "  " + method + ": " + o.reason + (s.found ? "" : " (face not matched)");
  std::string l2 =
      "nostril " + (s.nostril_err_iod ? num(*s.nostril_err_iod, 2) : std::string("-")) +
      " IOD, mouth " + (s.mouth_err_iod ? num(*s.mouth_err_iod, 2) : std::string("-")) + " IOD";
  if (f.truth.open) l2 += std::string(", truth ") + (*f.truth.open ? "open" : "closed");
  if (s.open_pred) l2 += std::string(", said ") + (*s.open_pred ? "open" : "closed");
  const std::string l3 = "face R " + num(f.face_red_median, 0) + ", thesis skin " +
                         num(f.thesis_skin_share * 100, 0) + "% of face, skin median R " +
                         std::to_string(o.skin_median_r) + ", t " +
                         std::to_string(o.dark_threshold) + ", " +
                         std::to_string(o.nostril_candidates) + " nostril candidates";
  int y = img.rows + 17;
  for (const auto& l : {l1, l2, l3}) {
    cv::putText(out, l, {6, y}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1,
                cv::LINE_AA);
    y += 19;
  }
  return out;
}

double badness(const FaceRecord& f, size_t m) {
  const Score& s = f.scores[m];
  double b = s.found ? 0.0 : 10.0;
  if (f.truth.points) b += s.nostril_err_iod ? std::min(*s.nostril_err_iod, 5.0) : 5.0;
  if (f.truth.open && s.open_pred && *s.open_pred != *f.truth.open) b += 1.0;
  return b;
}

// Where a wrong nostril midpoint landed, by the nearest 68-point feature.
std::string nostril_miss_place(const FaceRecord& f, cv::Point2f p) {
  const Landmarks68& l = *f.landmarks;
  cv::Point2f eyes(0, 0), brows(0, 0);
  for (int i = 36; i <= 47; ++i) eyes += l[i] * (1.0f / 12);
  for (int i = 17; i <= 26; ++i) brows += l[i] * (1.0f / 10);
  const cv::Rect2f& box = f.truth.face_box;
  if (!box.contains(p)) return "outside the face";
  const std::pair<const char*, cv::Point2f> places[] = {
      {"nostrils (> 0.10 IOD off)", f.truth.points->nostril_mid},
      {"eyes", eyes},
      {"brows", brows},
      {"nose bridge", l[28]},
      {"mouth", f.truth.points->mouth_centre},
      {"chin", l[8]}};
  std::string best;
  double bd = 1e18;
  for (const auto& [name, q] : places) {
    const double d = cv::norm(p - q);
    if (d < bd) {
      bd = d;
      best = name;
    }
  }
  return best;
}

}  // namespace

// ---------------------------------------------------------------- the report
namespace {

constexpr const char* kInSample = "in-sample (the shipped model was trained on these faces)";

bool folder_in_sample(const std::string& name) {
  const auto& v = shipped_model_folders();
  return std::find(v.begin(), v.end(), name) != v.end();
}

// "in-sample (...)" naming the methods when the run has others too, empty when no method runs the
// built-in model.
std::string in_sample_text(const EvalRun& run, const ReportOptions& opt) {
  std::string names;
  int k = 0;
  for (const auto& m : run.methods)
    if (std::count(opt.in_sample_methods.begin(), opt.in_sample_methods.end(), m.name) > 0)
      names += (k++ ? ", `" : "`") + m.name + "`";
  if (k == 0) return {};
  return "- " + names + ": " + kInSample;
}

bool is_report_image(const fs::path& p, const std::string& ext) {
  const std::string n = p.filename().string();
  return p.extension() == ext && n.size() > ext.size();
}

}  // namespace

std::vector<fs::path> previous_report_files(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const char* n : {"report.md", "report.html"})
    if (fs::is_regular_file(dir / n, ec)) out.push_back(dir / n);
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (e.is_regular_file(ec) && n.rfind("faces_", 0) == 0 && e.path().extension() == ".csv")
      out.push_back(e.path());
  }
  // gallery/<folder>_<method>_<k>.jpg and plots/<folder>_{nostril,mouth}_ced.png only.
  for (const auto& e : fs::directory_iterator(dir / "gallery", ec)) {
    const std::string stem = e.path().stem().string();
    const size_t u = stem.rfind('_');
    const bool numbered =
        u != std::string::npos && u + 1 < stem.size() &&
        std::all_of(stem.begin() + static_cast<std::ptrdiff_t>(u + 1), stem.end(),
                    [](char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; });
    if (e.is_regular_file(ec) && numbered && is_report_image(e.path(), ".jpg"))
      out.push_back(e.path());
  }
  for (const auto& e : fs::directory_iterator(dir / "plots", ec)) {
    const std::string stem = e.path().stem().string();
    const auto ends = [&](const std::string& t) {
      return stem.size() > t.size() && stem.compare(stem.size() - t.size(), t.size(), t) == 0;
    };
    if (e.is_regular_file(ec) && is_report_image(e.path(), ".png") &&
        (ends("_nostril_ced") || ends("_mouth_ced")))
      out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

namespace {

// Removes the files of an earlier report and creates the folder with plots/ and gallery/.
void prepare_report_folder(const fs::path& dir) {
  std::error_code ec;
  // The files of an earlier report go first (a folder or method no longer in the run would
  // leave its CSV and pictures behind); anything else in the folder stays.
  for (const auto& p : previous_report_files(dir)) fs::remove(p, ec);
  fs::create_directories(dir / "plots", ec);
  fs::create_directories(dir / "gallery", ec);
  if (!fs::is_directory(dir / "gallery"))
    throw IoError("cannot create the report folder '" + dir.string() + "'");
}

// The title, the command line and the methods and crops of the run.
void add_introduction(Doc& d, const EvalRun& run, const ReportOptions& opt) {
  d.h(1, "mealassist evaluate: face, nostrils, mouth on real faces");
  if (!opt.command.empty()) d.code(opt.command);
  std::string methods;
  for (const auto& m : run.methods) methods += (methods.empty() ? "`" : ", `") + m.name + "`";
  d.p("Methods, all on the same 640x480 crops: " + methods +
      ". Crops: a 4:3 window around each annotated face, face width 1/" +
      num(run.options.crop.window_scale, 1) + " of it, scaled to 640x480 (" +
      (run.options.crop.pad_black ? "black" : "border-replicate") +
      " padding where the window leaves the photo). Method and definitions: docs/evaluation.md. "
      "Run time " +
      format_seconds(run.seconds) + ".");
}

// One table of targets per vision preset.
void add_targets(Doc& d, const EvalRun& run, const ReportOptions& opt) {
  for (size_t m = 0; m < run.methods.size(); ++m) {
    if (!run.methods[m].is_vision) continue;
    const auto checks = check_targets(run, m);
    if (checks.empty()) continue;
    d.h(2, "Targets, preset `" + run.methods[m].name + "`");
    Table t{{"target", "folder", "measured", "met", "note"}, {}};
    const bool model_in_sample = std::count(opt.in_sample_methods.begin(),
                                            opt.in_sample_methods.end(), run.methods[m].name) > 0;
    for (const auto& c : checks) {
      const bool ms = c.target.find("ms") != std::string::npos;
      const bool in_sample = model_in_sample && folder_in_sample(c.folder);
      t.rows.push_back({c.target, in_sample ? c.folder + ", " + std::string(kInSample) : c.folder,
                        ms ? num(c.value, 1) + " ms" : pct(c.value),
                        std::string(c.met ? "**yes**" : "no") + (in_sample ? " (in-sample)" : ""),
                        c.note});
    }
    d.table(t);
  }
}

// Overview of the folders: what was found, taken and left out of each.
void add_data_table(Doc& d, const EvalRun& run) {
  d.h(2, "Data");
  Table t{{"folder", "formats", "faces annotated", "taken", "evaluated",
           "grayscale (photos / faces) left out", "unreadable images", "skipped files",
           "faces left out", "unannotated images", "landmarks"},
          {}};
  for (const auto& f : run.folders) {
    std::string formats;
    for (const auto& x : f.dataset.formats) formats += (formats.empty() ? "" : ", ") + x;
    std::string src = "none (boxes only)";
    if (!f.dataset.faces.empty() &&
        f.dataset.faces.front().landmark_source == LandmarkSource::human)
      src = "human (300-W)";
    else if (!f.dataset.faces.empty() &&
             f.dataset.faces.front().landmark_source == LandmarkSource::machine)
      src = "dlib output (reference only)";
    t.rows.push_back(
        {f.dataset.name, formats.empty() ? "-" : formats, std::to_string(f.dataset.faces.size()),
         std::to_string(f.considered), std::to_string(f.faces.size()),
         std::to_string(f.grayscale_images) + " / " + std::to_string(f.grayscale_faces),
         std::to_string(f.unreadable.size()), std::to_string(f.dataset.skipped.size()),
         std::to_string(f.bad_faces.size()), std::to_string(f.dataset.unannotated_images), src});
  }
  d.table(t);
}

// The files and faces left out, with the reason for each (at most 25 skipped files a folder).
void add_skipped_files(Doc& d, const EvalRun& run) {
  std::string skipped;
  for (const auto& f : run.folders) {
    int k = 0;
    for (const auto& s : f.dataset.skipped) {
      if (k++ == 25) {
        skipped += "- " + f.dataset.name + ": ... " +
                   std::to_string(f.dataset.skipped.size() - 25) + " more\n";
        break;
      }
      skipped += "- " + f.dataset.name + "/" + s.file + ": " + s.reason + "\n";
    }
    for (const auto& s : f.unreadable)
      skipped += "- " + f.dataset.name + "/" + s.file + ": " + s.reason + "\n";
    for (const auto& s : f.bad_faces)
      skipped += "- " + f.dataset.name + " face " + s.file + ": " + s.reason + "\n";
  }
  if (!skipped.empty()) {
    d.p("Files reported and skipped:");
    d.code(skipped);
  }
}

// What the sections of one folder read: the run, the folder, its faces, each method's summary
// over them and the indices of the vision presets.
struct FolderSection {
  const EvalRun& run;
  const ReportOptions& opt;
  const FolderRun& f;
  std::vector<const FaceRecord*> faces;
  std::vector<std::pair<std::string, MethodSummary>> sums;  // name, summary; run.methods' order
  std::vector<size_t> vis;                                  // the vision presets' indices
};

// The folder's heading, and what its figures measure when in-sample or against machine points.
void add_folder_heading(Doc& d, const FolderSection& sec) {
  const EvalRun& run = sec.run;
  const ReportOptions& opt = sec.opt;
  const FolderRun& f = sec.f;
  const std::string in_sample =
      folder_in_sample(f.dataset.name) ? in_sample_text(run, opt) : std::string();
  d.h(2, "Folder `" + f.dataset.name + "` (" + std::to_string(f.faces.size()) + " faces, " +
             format_seconds(f.seconds) + ")" + (in_sample.empty() ? "" : " " + in_sample));
  if (!in_sample.empty())
    d.p("The built-in alignment model was trained on every face of this folder: its figures here "
        "are "
        "in-sample, not held-out. Held-out figures: `mealassist evaluate --fold K/N --model M` "
        "with M from "
        "`mealassist train --skip-fold K/N` (scripts/evaluate_folds.sh).");
  const bool machine = f.faces.front().landmark_source == LandmarkSource::machine;
  if (machine)
    d.p("Landmark errors here are measured against dlib's own 68 points shipped with the data "
        "(machine output, "
        "not human ground truth): they show agreement with dlib, and the dlib-hog68 row is not a "
        "fair score. "
        "Open/closed truth is the human label.");
}

// The main table: each method's face, nostril, mouth and open/closed figures and its time.
void add_method_table(Doc& d, const FolderSection& sec) {
  const EvalRun& run = sec.run;
  const auto& sums = sec.sums;
  Table t{{"method", "face found", "nostril <= 0.10 IOD", "nostril median err", "mouth <= 0.15 IOD",
           "mouth median err", "open acc", "open precision", "open recall", "open acc (face found)",
           "ms median", "ms p95"},
          {}};
  for (size_t m = 0; m < sums.size(); ++m) {
    const auto& [name, s] = sums[m];
    const bool pts = run.methods[m].has_nostrils && s.with_points > 0;
    const bool op = run.methods[m].has_open && s.open.total() > 0;
    t.rows.push_back({"`" + name + "`", pct(s.found_rate()) + " (" + frac(s.found, s.faces) + ")",
                      pts ? pct(s.nostril_within(kNostrilTarget)) : "-",
                      pts ? num(quantile(s.nostril, 0.5)) : "-",
                      pts ? pct(s.mouth_within(kMouthTarget)) : "-",
                      pts ? num(quantile(s.mouth, 0.5)) : "-", op ? pct(s.open.accuracy()) : "-",
                      op ? pct(s.open.precision()) : "-", op ? pct(s.open.recall()) : "-",
                      op ? pct(s.open_when_found.accuracy()) : "-",
                      num(quantile(s.time_ms, 0.5), 1), num(quantile(s.time_ms, 0.95), 1)});
  }
  d.table(t);
  d.p("Shares are of all evaluated faces (a face the method misses counts as a failure of every "
      "point "
      "metric). Median errors are over the faces where the method gave that point. Open/closed: "
      "no face or no "
      "open mouth found = \"closed\" (the spoon stays).");
}

// The trade a higher cut on the measured ratio buys (DetectorConfig::align_open_gap): fewer
// closed mouths called open, and fewer open ones.
void add_cut_table(Doc& d, const FolderSection& sec) {
  Table tr{
      {"method", "cut on its ratio", "closed called open", "clearly closed (<= 0.10) called open",
       "open called open", "clearly open (>= 0.20) called open"},
      {}};
  for (const auto& [name, s] : sec.sums)
    for (const double cut : {0.15, 0.18, 0.19, 0.20, 0.22, 0.25}) {
      const OpeningSummary o = summarise_opening(s, cut, kMouthOpenRatio);
      if (o.measured == 0) break;
      const Confusion& c = o.cut;
      tr.rows.push_back({"`" + name + "`", num(cut, 2), share(c.fp, c.fp + c.tn),
                         share(o.clear_closed_called_open, o.clear_closed),
                         share(c.tp, c.tp + c.fn), share(o.clear_open_called_open, o.clear_open)});
    }
  d.p("The same ratios with a higher cut on the method's ratio (the truth still open above "
      "0.15): what `--set align_open_gap=CUT` trades.");
  d.table(tr);
}

// The methods' own open / closed answers against the truth's ratio, with the clear cases.
void add_answer_table(Doc& d, const FolderSection& sec) {
  Table t{{"method", "open/closed", "closed called open", "clearly closed (<= 0.10) called open",
           "open called open", "clearly open (>= 0.20) called open"},
          {}};
  for (const auto& [name, s] : sec.sums) {
    const OpeningSummary o = summarise_answers(s);
    if (o.faces == 0) continue;
    const Confusion& c = o.cut;
    t.rows.push_back({"`" + name + "`", pct(c.accuracy()), share(c.fp, c.fp + c.tn),
                      share(o.clear_closed_called_open, o.clear_closed), share(c.tp, c.tp + c.fn),
                      share(o.clear_open_called_open, o.clear_open)});
  }
  if (t.rows.empty()) return;
  d.p("Each method's own open / closed answer (the `default` preset's: its opening capped by the "
      "68-point lips, over `align_open_gap`) against the truth's ratio over 0.15; a face not "
      "found = closed.");
  d.table(t);
}

// The opening ratio, for the methods that measure one.
void add_opening_table(Doc& d, const FolderSection& sec) {
  const auto& sums = sec.sums;
  Table op{
      {"method", "ratio median err", "ratio p90 err", "open/closed at 0.15", "closed called open",
       "clearly closed (<= 0.10) called open", "clearly open (>= 0.20) called open"},
      {}};
  for (const auto& [name, s] : sums) {
    const OpeningSummary o = summarise_opening(s);
    if (o.measured == 0) continue;
    const Confusion& c = o.cut;
    const double false_open = c.fp + c.tn > 0 ? static_cast<double>(c.fp) / (c.fp + c.tn) : kNaN;
    op.rows.push_back({"`" + name + "`", num(o.median_err), num(o.p90_err), pct(c.accuracy()),
                       pct(false_open) + " (" + frac(c.fp, c.fp + c.tn) + ")",
                       share(o.clear_closed_called_open, o.clear_closed),
                       share(o.clear_open_called_open, o.clear_open)});
  }
  if (!op.rows.empty()) {
    d.h(3, "Mouth opening: inner-lip gap / mouth width against the truth's 68 points");
    d.table(op);
    d.p("Errors over the faces the method found; the open/closed columns cut both ratios at "
        "0.15 (a face "
        "not found = closed) and count every face with points. The truth is the folder's own "
        "68 points.");
    add_cut_table(d, sec);
    add_answer_table(d, sec);
  }
}

// How well one cut of the 68 points' inner-lip gap agrees with the human open/closed labels.
void add_label_agreement(Doc& d, const FolderSection& sec) {
  if (const LabelGapAgreement g = label_gap_agreement(sec.faces); g.faces > 0)
    d.p("The human open/closed labels against this folder's own 68 points (" +
        std::to_string(g.faces) + " faces): the best single cut of their inner-lip gap ratio, " +
        num(g.best_cut, 2) + ", agrees with " + pct(g.best_agreement) +
        " of the labels; the 0.15 cut with " + pct(g.agreement_at_default) + "; " +
        pct(g.open_below_default) +
        " of the \"open\" labels have a ratio of 0.15 or less (cuts 0.00 .. 0.50 in steps "
        "of 0.01).");
}

// The opening ratio's error by condition, for the methods that measure one: median / p90 of
// |measured - true| over the faces found, and how many those are. `by_cond`: each condition's
// faces and the summary of each method on them (run.methods' order).
using ConditionSums = std::map<std::string, std::pair<std::size_t, std::vector<MethodSummary>>>;
void add_opening_conditions(Doc& d, const FolderSection& sec, const ConditionSums& by_cond) {
  std::vector<size_t> ms;
  for (size_t m = 0; m < sec.sums.size(); ++m)
    if (summarise_opening(sec.sums[m].second).measured > 0) ms.push_back(m);
  if (ms.empty()) return;
  Table c{{"condition", "faces"}, {}};
  for (size_t m : ms) c.head.push_back("`" + sec.sums[m].first + "` median / p90 (measured)");
  for (const auto& [cond, sums] : by_cond) {
    std::vector<std::string> row{cond, std::to_string(sums.first)};
    for (size_t m : ms) {
      const OpeningSummary o = summarise_opening(sums.second[m]);
      row.push_back(o.measured == 0 ? std::string("-")
                                    : num(o.median_err) + " / " + num(o.p90_err) + " (" +
                                          std::to_string(o.measured) + ")");
    }
    c.rows.push_back(row);
  }
  d.h(3, "Mouth opening by condition (error of inner-lip gap / mouth width)");
  d.table(c);
}

// The figures by condition (pose, light) of the truth landmarks.
void add_conditions(Doc& d, const FolderSection& sec) {
  const EvalRun& run = sec.run;
  const auto& faces = sec.faces;
  std::map<std::string, std::vector<const FaceRecord*>> by_cond;
  for (const auto* r : faces)
    for (const auto& c : r->conditions) by_cond[c].push_back(r);
  if (!by_cond.empty()) {
    Table c{{"condition", "faces"}, {}};
    for (const auto& m : run.methods)
      c.head.push_back("`" + m.name + "` found / nos / mouth / open");
    ConditionSums cond_sums;
    for (const auto& [cond, list] : by_cond) {
      std::vector<std::string> row{cond, std::to_string(list.size())};
      auto& [count, sums] = cond_sums[cond];
      count = list.size();
      for (size_t m = 0; m < run.methods.size(); ++m) {
        const MethodSummary& s = sums.emplace_back(summarise(list, m));
        const bool pts = run.methods[m].has_nostrils && s.with_points > 0;
        const bool op = run.methods[m].has_open && s.open.total() > 0;
        const auto p0 = [](double v) {
          return std::isfinite(v) ? std::to_string(static_cast<int>(std::lround(v * 100)))
                                  : std::string("-");
        };
        row.push_back(p0(s.found_rate()) + " / " +
                      (pts ? p0(s.nostril_within(kNostrilTarget)) : "-") + " / " +
                      (pts ? p0(s.mouth_within(kMouthTarget)) : "-") + " / " +
                      (op ? p0(s.open.accuracy()) : "-"));
      }
      c.rows.push_back(row);
    }
    d.h(3,
        "By condition (percent: face found / nostril <= 0.10 IOD / mouth <= 0.15 IOD / "
        "open-closed accuracy)");
    d.table(c);
    d.p("Pose from the truth landmarks: yaw index = nose tip on the eye line (0 frontal, +-1 "
        "over an eye "
        "corner), pitch index = nose tip along eyes->mouth, roll = eye-line angle; light = "
        "median red of the "
        "face's middle (the thesis's skin rule needs R < 160). See docs/evaluation.md.");
    add_opening_conditions(d, sec, cond_sums);
  }
}

// Why the vision presets stopped on the faces: reasons, misplaced faces and nostril pairs,
// nostril darkness against the detector's threshold.
Table detector_outcomes(const FolderSection& sec) {
  const EvalRun& run = sec.run;
  const auto& faces = sec.faces;
  const auto& sums = sec.sums;
  const auto& vis = sec.vis;
  std::set<std::string> reasons;
  for (size_t m : vis)
    for (const auto& [r, n] : sums[m].second.reasons) reasons.insert(r);
  Table rt{{"detector outcome"}, {}};
  for (size_t m : vis) rt.head.push_back("`" + run.methods[m].name + "`");
  for (const auto& r : reasons) {
    std::vector<std::string> row{"reason `" + r + "`"};
    for (size_t m : vis) {
      const auto it = sums[m].second.reasons.find(r);
      row.push_back(std::to_string(it == sums[m].second.reasons.end() ? 0 : it->second));
    }
    rt.rows.push_back(row);
  }
  std::vector<std::string> off{"face reported but off the annotated face"};
  for (size_t m : vis) {
    int n = 0;
    for (const auto* r : faces) n += r->outputs[m].face && !r->scores[m].found;
    off.push_back(std::to_string(n));
  }
  rt.rows.push_back(off);
  // Where wrong nostril pairs land.
  std::map<std::string, std::map<size_t, int>> miss;
  for (size_t m : vis)
    for (const auto* r : faces) {
      const auto& o = r->outputs[m];
      if (!r->landmarks || !o.nostril_mid || !r->scores[m].nostril_err_iod) continue;
      if (*r->scores[m].nostril_err_iod <= kNostrilTarget) continue;
      ++miss["wrong nostril pair, nearest feature: " + nostril_miss_place(*r, *o.nostril_mid)][m];
    }
  for (const auto& [what, per] : miss) {
    std::vector<std::string> row{what};
    for (size_t m : vis) row.push_back(std::to_string(per.count(m) ? per.at(m) : 0));
    rt.rows.push_back(row);
  }
  // Were the true nostrils dark enough for the detector's own threshold t?
  std::vector<std::string> dark{
      "true nostrils both darker than the detector's t (faces where t was set)"};
  for (size_t m : vis) {
    int n = 0, k = 0;
    for (const auto* r : faces) {
      if (r->nostril_min_red < 0 || r->outputs[m].dark_threshold <= 0) continue;
      ++n;
      k += r->nostril_min_red < r->outputs[m].dark_threshold;
    }
    dark.push_back(frac(k, n));
  }
  rt.rows.push_back(dark);
  return rt;
}

// Where mealassist's detector failed: the outcome table and the skin rule's share of the faces.
void add_detector_outcomes(Doc& d, const FolderSection& sec) {
  if (sec.vis.empty()) return;
  const auto& faces = sec.faces;
  d.h(3, "Where mealassist's detector stops (faces)");
  d.table(detector_outcomes(sec));
  std::vector<double> shares;
  for (const auto* r : faces) shares.push_back(r->thesis_skin_share);
  const auto low = std::count_if(shares.begin(), shares.end(), [](double v) { return v < 0.2; });
  d.p("Skin: the thesis's skin rule accepts a median " + pct(quantile(shares, 0.5)) +
      " of the pixels of the true face box (landmark bounding box); " +
      frac(static_cast<int>(low), static_cast<int>(shares.size())) +
      " faces have less than 20 %. Nostril darkness: for each true nostril the darkest R "
      "within 0.04 IOD, the "
      "brighter of the two, compared with the t (R < t is dark) the detector chose on that "
      "face.");
}

// The cumulative error curves of the methods that give points (plots/<folder>_*_ced.png).
void add_error_plots(Doc& d, const FolderSection& sec) {
  const EvalRun& run = sec.run;
  const ReportOptions& opt = sec.opt;
  const FolderRun& f = sec.f;
  const auto& sums = sec.sums;
  bool any_points = false;
  for (size_t m = 0; m < sums.size(); ++m)
    any_points |= run.methods[m].has_nostrils && sums[m].second.with_points > 0;
  if (any_points) {
    std::vector<std::pair<std::string, MethodSummary>> pts;
    for (size_t m = 0; m < sums.size(); ++m)
      if (run.methods[m].has_nostrils) pts.push_back(sums[m]);
    const std::string base = safe(f.dataset.name);
    const std::string pn = "plots/" + base + "_nostril_ced.png",
                      pm = "plots/" + base + "_mouth_ced.png";
    const cv::Mat a = ced_plot(f.dataset.name + ": nostril midpoint", pts, true, kNostrilTarget);
    const cv::Mat b = ced_plot(f.dataset.name + ": mouth centre", pts, false, kMouthTarget);
    if (!cv::imwrite((opt.dir / pn).string(), a))
      throw IoError("cannot write '" + (opt.dir / pn).string() + "'");
    if (!cv::imwrite((opt.dir / pm).string(), b))
      throw IoError("cannot write '" + (opt.dir / pm).string() + "'");
    d.h(3, "Error distribution (share of faces with error <= x; misses never reach the curve)");
    d.images({{pn, "nostril midpoint, cumulative"}, {pm, "mouth centre, cumulative"}});
  }
}

// The worst cases of each vision preset, drawn (gallery/<folder>_<method>_<k>.jpg).
void add_gallery(Doc& d, const FolderSection& sec) {
  const EvalRun& run = sec.run;
  const ReportOptions& opt = sec.opt;
  const FolderRun& f = sec.f;
  const auto& faces = sec.faces;
  for (size_t m : sec.vis) {
    std::vector<const FaceRecord*> order = faces;
    std::stable_sort(order.begin(), order.end(), [&](const FaceRecord* x, const FaceRecord* y) {
      return badness(*x, m) > badness(*y, m);
    });
    std::vector<std::pair<std::string, std::string>> imgs;
    fs::path last;
    cv::Mat photo;
    for (int k = 0; k < opt.gallery_per_method && k < static_cast<int>(order.size()); ++k) {
      const FaceRecord& r = *order[static_cast<size_t>(k)];
      if (badness(r, m) <= 0.0) break;
      if (r.image != last) {
        std::string why;
        photo = io::try_load_image_bgr(r.image.string(), why);
        last = r.image;
      }
      if (photo.empty()) continue;
      const cv::Mat crop = render_crop(photo, r.crop, run.options.crop);
      const std::string name = "gallery/" + safe(f.dataset.name) + "_" + safe(run.methods[m].name) +
                               "_" + std::to_string(k + 1) + ".jpg";
      write_image(opt.dir / name, draw_case(crop, r, m, run.methods[m].name));
      imgs.emplace_back(name, r.id + ": " + r.outputs[m].reason);
    }
    if (!imgs.empty()) {
      d.h(3, "Worst cases of `" + run.methods[m].name +
                 "` (green: truth box, nostrils, mouth centre; red: "
                 "detected face, nostrils, mouth; orange: mouth search rectangle)");
      d.images(imgs);
    }
  }
}

// Every face's result, one CSV row each.
std::string face_csv(const FolderSection& sec) {
  const EvalRun& run = sec.run;
  const FolderRun& f = sec.f;
  const auto& faces = sec.faces;
  std::ostringstream csv;
  csv << "id,image,conditions";
  for (const auto& m : run.methods)
    csv << ',' << m.name << "_found," << m.name << "_nostril_iod," << m.name << "_mouth_iod,"
        << m.name << "_open," << m.name << "_reason," << m.name << "_ms"
        << (m.is_vision ? "," + m.name + "_nostril_candidates," + m.name + "_dark_threshold," +
                              m.name + "_skin_median_r"
                        : std::string())
        << ',' << m.name << "_opening," << m.name << "_open_score";
  csv << ",truth_open,truth_opening,face_red_median,thesis_skin_share,nostril_min_red,iod_px,"
         "yaw_index,pitch_index,roll_deg\n";
  for (const auto* r : faces) {
    std::string conds;
    for (const auto& c : r->conditions) conds += (conds.empty() ? "" : ";") + c;
    csv << '"' << r->id << "\",\"" << fs::relative(r->image, f.dataset.root).generic_string()
        << "\",\"" << conds << '"';
    for (size_t m = 0; m < run.methods.size(); ++m) {
      const Score& s = r->scores[m];
      csv << ',' << (s.found ? 1 : 0) << ','
          << (s.nostril_err_iod ? num(*s.nostril_err_iod, 4) : "") << ','
          << (s.mouth_err_iod ? num(*s.mouth_err_iod, 4) : "") << ','
          << (s.open_pred ? (*s.open_pred ? "1" : "0") : "") << ',' << r->outputs[m].reason << ','
          << num(r->outputs[m].time_ms, 2);
      if (run.methods[m].is_vision)
        csv << ',' << r->outputs[m].nostril_candidates << ',' << r->outputs[m].dark_threshold << ','
            << r->outputs[m].skin_median_r;
      const auto& o = r->outputs[m];
      csv << ',' << (o.opening ? num(*o.opening, 6) : "") << ','
          << (o.open_score ? num(*o.open_score, 4) : "");
    }
    csv << ',' << (r->truth.open ? (*r->truth.open ? "1" : "0") : "") << ','
        << (r->truth.points ? num(r->truth.points->mouth_open_ratio, 6) : "") << ','
        << num(r->face_red_median, 0) << ',' << num(r->thesis_skin_share, 3) << ','
        << (r->nostril_min_red >= 0 ? std::to_string(r->nostril_min_red) : "") << ','
        << (r->truth.points ? num(r->truth.points->iod_px, 1) : "") << ','
        << (r->pose ? num(r->pose->yaw_index, 3) + "," + num(r->pose->pitch_index, 3) + "," +
                          num(r->pose->roll_deg, 1)
                    : std::string(",,"))
        << '\n';
  }
  return csv.str();
}

// One folder's sections, and its faces_<folder>.csv.
void add_folder(Doc& d, const EvalRun& run, const ReportOptions& opt, const FolderRun& f) {
  FolderSection sec{run, opt, f, all_faces(f), {}, {}};
  for (size_t m = 0; m < run.methods.size(); ++m)
    sec.sums.emplace_back(run.methods[m].name, summarise(sec.faces, m));
  for (size_t m = 0; m < run.methods.size(); ++m)
    if (run.methods[m].is_vision) sec.vis.push_back(m);
  add_folder_heading(d, sec);
  add_method_table(d, sec);
  add_opening_table(d, sec);
  add_label_agreement(d, sec);
  add_conditions(d, sec);
  add_detector_outcomes(d, sec);
  add_error_plots(d, sec);
  add_gallery(d, sec);
  const std::string csv_name = "faces_" + safe(f.dataset.name) + ".csv";
  write_file(opt.dir / csv_name, face_csv(sec));
  d.p("Every face's result: `" + csv_name + "`.");
}

// False faces on the face-free photos.
void add_face_free(Doc& d, const EvalRun& run) {
  if (run.face_free.empty() && run.face_free_problems.empty()) return;
  d.h(2, "False faces on face-free photos");
  std::set<std::string> names;
  for (const auto& r : run.face_free) names.insert(r.image);
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
  d.p("Photos (OpenCV samples, no human face, checked by eye): " + list +
      ". Each gives 5 views at 640x480: the whole photo (largest centred 4:3 window) and its "
      "four 4:3 quarters.");
  Table t{{"method", "views with a face", "photos with a face", "ms median", "photos hit"}, {}};
  for (size_t m = 0; m < run.methods.size(); ++m) {
    const FaceFreeSummary s = summarise_face_free(run, m);
    std::string hit;
    for (const auto& n : s.images_hit) hit += (hit.empty() ? "" : ", ") + n;
    t.rows.push_back({"`" + run.methods[m].name + "`",
                      pct(s.views ? static_cast<double>(s.views_with_face) / s.views : kNaN) +
                          " (" + frac(s.views_with_face, s.views) + ")",
                      frac(s.images_with_face, s.images), num(quantile(s.time_ms, 0.5), 1),
                      hit.empty() ? "-" : hit});
  }
  d.table(t);
  if (!run.face_free_problems.empty()) {
    std::string p;
    for (const auto& s : run.face_free_problems) p += "- " + s.file + ": " + s.reason + "\n";
    d.code(p);
  }
}

}  // namespace

void write_report(const EvalRun& run, const ReportOptions& opt) {
  prepare_report_folder(opt.dir);
  Doc d;
  add_introduction(d, run, opt);
  add_targets(d, run, opt);
  add_data_table(d, run);
  add_skipped_files(d, run);
  for (const auto& f : run.folders)
    if (!f.faces.empty()) add_folder(d, run, opt, f);
  add_face_free(d, run);
  write_file(opt.dir / "report.md", d.markdown());
  write_file(opt.dir / "report.html", d.html("mealassist evaluate"));
}

std::string summary_text(const EvalRun& run) {
  std::ostringstream o;
  for (const auto& f : run.folders) {
    if (f.faces.empty()) {
      o << f.dataset.name << ": no evaluated faces (" << f.dataset.skipped.size()
        << " files skipped, " << f.grayscale_faces << " grayscale faces)\n";
      continue;
    }
    o << f.dataset.name << " (" << f.faces.size() << " faces):\n";
    const auto faces = all_faces(f);
    for (size_t m = 0; m < run.methods.size(); ++m) {
      const MethodSummary s = summarise(faces, m);
      char line[320];
      std::snprintf(
          line, sizeof line,
          "  %-12s found %7s  nostril<=.10 %7s  mouth<=.15 %7s  open acc %7s  %7s ms\n",
          run.methods[m].name.c_str(), pct(s.found_rate()).c_str(),
          run.methods[m].has_nostrils && s.with_points
              ? pct(s.nostril_within(kNostrilTarget)).c_str()
              : "-",
          run.methods[m].has_nostrils && s.with_points ? pct(s.mouth_within(kMouthTarget)).c_str()
                                                       : "-",
          run.methods[m].has_open && s.open.total() ? pct(s.open.accuracy()).c_str() : "-",
          num(quantile(s.time_ms, 0.5), 1).c_str());
      o << line;
    }
  }
  if (!run.face_free.empty()) {
    o << "face-free views:\n";
    for (size_t m = 0; m < run.methods.size(); ++m) {
      const FaceFreeSummary s = summarise_face_free(run, m);
      o << "  " << run.methods[m].name << ": " << s.views_with_face << "/" << s.views << " views, "
        << s.images_with_face << "/" << s.images << " photos with a false face\n";
    }
  }
  return o.str();
}

}  // namespace mealassist::eval
