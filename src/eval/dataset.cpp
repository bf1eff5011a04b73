#include "mealassist/eval/dataset.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "mealassist/common/error.hpp"
#include "mealassist/common/text.hpp"
#include "mealassist/io/checked_file.hpp"

namespace fs = std::filesystem;

namespace mealassist::eval {

namespace {

// The mouth-open set's selfie-style crops are named NNNNN_k (five digits, a face number);
// its HELEN crops <helenid>_<face>_k, and a few HELEN ids have one underscore too.
bool is_selfie_name(const std::string& stem) {
  const auto u = stem.find('_');
  if (u != 5 || u + 1 >= stem.size()) return false;
  const auto digits = [](char c) { return c >= '0' && c <= '9'; };
  return std::all_of(stem.begin(), stem.begin() + 5, digits) &&
         std::all_of(stem.begin() + 6, stem.end(), digits);
}

std::string trim(std::string_view s) {
  size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return std::string(s.substr(a, b - a));
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::optional<double> to_double(std::string_view s) {
  const std::string t = trim(s);
  if (t.empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(t.c_str(), &end);
  if (end != t.c_str() + t.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::string read_text(const fs::path& file) {
  return io::read_regular_text(file.string(), "annotation file", io::kMaxAnnotationFileBytes);
}

bool is_image_ext(const std::string& ext) {
  static const std::set<std::string> kExt = {".jpg", ".jpeg", ".png", ".bmp",
                                             ".ppm", ".tif",  ".tiff"};
  return kExt.count(lower(ext)) > 0;
}

}  // namespace

Landmarks68 parse_pts(std::istream& in, const std::string& name) {
  std::vector<cv::Point2f> pts;
  std::string line;
  int line_no = 0;
  int declared = -1;
  bool header = false, in_braces = false, closed = false;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string t = trim(line);
    if (t.empty()) continue;
    const auto where = [&] { return "'" + name + "' line " + std::to_string(line_no); };
    if (closed) throw IoError(where() + ": text after the closing '}'");
    if (t.rfind("version:", 0) == 0) {
      if (!pts.empty() || header) throw IoError(where() + ": unexpected 'version:'");
      header = true;
      continue;
    }
    if (t.rfind("n_points:", 0) == 0) {
      const auto n = to_double(std::string_view(t).substr(9));
      // Range-checked before the conversion: 2147483648 or -1 must not become an int.
      if (!n || *n != std::floor(*n) || *n < 0 || *n > 1e6)
        throw IoError(where() + ": bad n_points '" +
                      printable_excerpt(trim(std::string_view(t).substr(9))) + "' (expected 68)");
      declared = static_cast<int>(*n);
      header = true;
      continue;
    }
    if (t == "{") {
      if (in_braces || !pts.empty()) throw IoError(where() + ": unexpected '{'");
      in_braces = true;
      continue;
    }
    if (t == "}") {
      if (!in_braces) throw IoError(where() + ": '}' without '{'");
      in_braces = false;
      closed = true;
      continue;
    }
    if (header && !in_braces) throw IoError(where() + ": point outside '{ }'");
    std::istringstream ls(t);
    std::string xs, ys, extra;
    ls >> xs >> ys;
    const auto x = to_double(xs), y = to_double(ys);
    if (!x || !y || (ls >> extra))
      throw IoError(where() + ": expected two numbers 'x y', got '" + printable_excerpt(t) + "'");
    pts.emplace_back(static_cast<float>(*x - 1.0), static_cast<float>(*y - 1.0));
  }
  if (in_braces) throw IoError("'" + name + "': missing closing '}'");
  if (declared >= 0 && declared != 68)
    throw IoError("'" + name + "': n_points is " + std::to_string(declared) + ", expected 68");
  if (pts.size() != 68)
    throw IoError("'" + name + "': " + std::to_string(pts.size()) + " points, expected 68");
  Landmarks68 out;
  std::copy(pts.begin(), pts.end(), out.begin());
  return out;
}

Landmarks68 read_pts(const fs::path& file) {
  std::istringstream in(read_text(file));
  return parse_pts(in, file.string());
}

// ---- imglab XML: a tolerant scanner for the subset dlib's imglab writes ----
namespace {

// Attributes of the tag starting at text[pos] ('<'); sets end to the index after '>'.
std::map<std::string, std::string> tag_attributes(const std::string& text, size_t pos, size_t& end,
                                                  bool& self_closing) {
  std::map<std::string, std::string> attrs;
  size_t i = pos + 1;
  while (i < text.size() && !std::isspace(static_cast<unsigned char>(text[i])) && text[i] != '>' &&
         text[i] != '/')
    ++i;
  self_closing = false;
  while (i < text.size()) {
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    if (i >= text.size()) break;
    if (text[i] == '>') {
      end = i + 1;
      return attrs;
    }
    if (text[i] == '/' && i + 1 < text.size() && text[i + 1] == '>') {
      self_closing = true;
      end = i + 2;
      return attrs;
    }
    const size_t k0 = i;
    while (i < text.size() && text[i] != '=' &&
           !std::isspace(static_cast<unsigned char>(text[i])) && text[i] != '>')
      ++i;
    const std::string key = text.substr(k0, i - k0);
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    if (i >= text.size() || text[i] != '=')
      throw std::runtime_error("attribute '" + printable_excerpt(key) + "' without value");
    ++i;
    while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
    if (i >= text.size() || (text[i] != '\'' && text[i] != '"'))
      throw std::runtime_error("unquoted attribute '" + printable_excerpt(key) + "'");
    const char q = text[i++];
    const size_t v0 = i;
    while (i < text.size() && text[i] != q) ++i;
    if (i >= text.size())
      throw std::runtime_error("unterminated attribute '" + printable_excerpt(key) + "'");
    attrs[key] = text.substr(v0, i - v0);
    ++i;
  }
  throw std::runtime_error("unterminated tag");
}

// Position of the next element tag named `tag` ("<tag" followed by space, '/', '>').
size_t find_tag(const std::string& text, const std::string& tag, size_t from) {
  const std::string open = "<" + tag;
  for (size_t p = text.find(open, from); p != std::string::npos; p = text.find(open, p + 1)) {
    const size_t q = p + open.size();
    if (q < text.size() &&
        (std::isspace(static_cast<unsigned char>(text[q])) || text[q] == '>' || text[q] == '/'))
      return p;
  }
  return std::string::npos;
}

double attr_number(const std::map<std::string, std::string>& a, const std::string& key) {
  const auto it = a.find(key);
  if (it == a.end()) throw std::runtime_error("<box> without '" + printable_excerpt(key) + "'");
  const auto v = to_double(it->second);
  if (!v)
    throw std::runtime_error("<box> " + key + "='" + printable_excerpt(it->second) +
                             "' is not a number");
  return *v;
}

}  // namespace

std::vector<ImglabImage> parse_imglab(const std::string& text, const std::string& name) {
  if (find_tag(text, "dataset", 0) == std::string::npos ||
      find_tag(text, "images", 0) == std::string::npos)
    throw IoError("'" + name + "' is not a dlib imglab dataset (no <dataset><images>)");
  std::vector<ImglabImage> images;
  try {
    size_t pos = find_tag(text, "image", 0);
    while (pos != std::string::npos) {
      size_t end = 0;
      bool self_closing = false;
      auto attrs = tag_attributes(text, pos, end, self_closing);
      ImglabImage img;
      if (!attrs.count("file")) throw std::runtime_error("<image> without file=");
      img.file = attrs["file"];
      size_t close = self_closing ? end : text.find("</image>", end);
      if (close == std::string::npos)
        throw std::runtime_error("<image file='" + printable_excerpt(img.file) + "'> not closed");
      for (size_t b = find_tag(text, "box", end); b != std::string::npos && b < close;) {
        size_t bend = 0;
        bool bself = false;
        const auto ba = tag_attributes(text, b, bend, bself);
        ImglabBox box;
        box.box = cv::Rect2f(static_cast<float>(attr_number(ba, "left")),
                             static_cast<float>(attr_number(ba, "top")),
                             static_cast<float>(attr_number(ba, "width")),
                             static_cast<float>(attr_number(ba, "height")));
        if (box.box.width <= 0 || box.box.height <= 0)
          throw std::runtime_error("<box> with non-positive size");
        const auto ig = ba.find("ignore");
        box.ignore = ig != ba.end() && ig->second != "0";
        size_t next = find_tag(text, "box", bend);
        const size_t box_close = bself ? bend : text.find("</box>", bend);
        if (!bself) {
          for (size_t p = find_tag(text, "part", bend); p != std::string::npos && p < box_close;
               p = find_tag(text, "part", p + 1))
            ++box.parts;
          next = find_tag(text, "box", box_close);
        }
        img.boxes.push_back(box);
        b = next;
      }
      images.push_back(std::move(img));
      pos = find_tag(text, "image", close);
    }
  } catch (const std::runtime_error& e) {
    throw IoError("'" + name + "': " + e.what());
  }
  return images;
}

// ---- mouth-open CSV ----
namespace {

// Splits one CSV record (double quotes, "" escapes). Records here never span lines.
std::optional<std::vector<std::string>> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < line.size() && line[i + 1] == '"') {
          cur += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        cur += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  if (quoted) return std::nullopt;
  out.push_back(cur);
  return out;
}

std::optional<bool> to_flag(const std::string& s) {
  const std::string t = lower(trim(s));
  if (t == "1" || t == "true") return true;
  if (t == "0" || t == "false") return false;
  return std::nullopt;
}

}  // namespace

std::vector<MouthOpenRow> parse_mouth_open_csv(const std::string& text, const std::string& name,
                                               std::vector<CsvProblem>& problems) {
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line)) throw IoError("'" + name + "' is empty");
  const auto header = split_csv(line);
  std::map<std::string, size_t> col;
  if (header)
    for (size_t i = 0; i < header->size(); ++i) col[lower(trim((*header)[i]))] = i;
  for (const char* need : {"filename", "mouth_open", "points"})
    if (!col.count(need))
      throw IoError("'" + name + "' has no column '" + need + "' (not a mouth-open CSV)");
  std::vector<MouthOpenRow> rows;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (trim(line).empty()) continue;
    const auto f = split_csv(line);
    const auto bad = [&](const std::string& why) { problems.push_back({line_no, why}); };
    if (!f) {
      bad("unterminated quote");
      continue;
    }
    if (f->size() < header->size()) {
      bad("only " + std::to_string(f->size()) + " columns");
      continue;
    }
    MouthOpenRow r;
    r.filename = trim((*f)[col["filename"]]);
    const auto open = to_flag((*f)[col["mouth_open"]]);
    if (r.filename.empty() || !open) {
      bad("bad filename or mouth_open");
      continue;
    }
    r.mouth_open = *open;
    if (col.count("smile")) r.smile = to_flag((*f)[col["smile"]]).value_or(false);
    std::vector<double> v;
    std::stringstream ps((*f)[col["points"]]);
    std::string tok;
    bool ok = true;
    while (std::getline(ps, tok, ',')) {
      const auto d = to_double(tok);
      if (!d) {
        ok = false;
        break;
      }
      v.push_back(*d);
    }
    if (!ok || v.size() != 136) {
      bad("points: expected 136 numbers, got " +
          (ok ? std::to_string(v.size()) : std::string("a non-number")));
      continue;
    }
    for (size_t i = 0; i < 68; ++i)
      r.points[i] = cv::Point2f(static_cast<float>(v[2 * i]), static_cast<float>(v[2 * i + 1]));
    rows.push_back(r);
  }
  return rows;
}

// ---- folder loader ----
namespace {

std::string rel(const fs::path& p, const fs::path& root) {
  return fs::relative(p, root).generic_string();
}

std::optional<fs::path> image_beside(const fs::path& pts) {
  for (const char* ext : {".jpg", ".png", ".jpeg", ".JPG", ".PNG", ".JPEG"}) {
    fs::path c = pts;
    c.replace_extension(ext);
    if (fs::exists(c)) return c;
  }
  return std::nullopt;
}

// Whether `p`, after resolving "..", "." and symbolic links, lies inside the folder `root`
// (already canonical): an annotation may only name images of its own dataset.
bool inside(const fs::path& p, const fs::path& root) {
  std::error_code ec;
  const fs::path c = fs::weakly_canonical(p, ec);
  if (ec) return false;
  const auto [r, q] = std::mismatch(root.begin(), root.end(), c.begin(), c.end());
  return r == root.end();
}

constexpr const char* kOutside = "lies outside the dataset folder (left out)";

// The image a CSV row names: images/<name> beside the CSV, else <name> beside it; "" in `why`
// when found, else why not.
std::optional<fs::path> csv_image(const fs::path& csv_dir, const std::string& name,
                                  const fs::path& root, std::string& why) {
  for (const fs::path& c : {csv_dir / "images" / name, csv_dir / name}) {
    if (!inside(c, root)) {
      why = std::string("image named in the CSV ") + kOutside;
      return std::nullopt;
    }
    if (fs::exists(c)) return c;
  }
  why = "image named in the CSV does not exist";
  return std::nullopt;
}

// Every regular file under dir (folders that cannot be read are skipped), sorted.
std::vector<fs::path> files_under(const fs::path& dir) {
  std::error_code ec;
  std::vector<fs::path> files;
  for (auto it =
           fs::recursive_directory_iterator(dir, fs::directory_options::skip_permission_denied, ec);
       it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (ec) break;
    if (it->is_regular_file(ec)) files.push_back(it->path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// Reads the annotation files of one folder into ds: the faces they give, the files skipped
// (with the reason) and the formats and images seen.
struct DatasetLoader {
  DatasetLoader(Dataset& d, const fs::path& folder, fs::path canonical)
      : ds(d), dir(folder), root(std::move(canonical)) {}

  // A 300-W .pts file: one face, its image beside it.
  void add_pts(const fs::path& f, const std::string& r) {
    try {
      FaceSample s;
      s.landmarks = read_pts(f);
      const auto img = image_beside(f);
      if (!img) {
        ds.skipped.push_back({r, "no image beside it (.jpg/.png)"});
        return;
      }
      s.id = fs::relative(f, dir).replace_extension().generic_string();
      s.image = *img;
      s.landmark_source = LandmarkSource::human;
      s.face_box = landmark_box(*s.landmarks);
      s.mouth_open = derive_points(*s.landmarks).mouth_open_ratio > kMouthOpenRatio;
      referenced.insert(fs::weakly_canonical(*img));
      ds.faces.push_back(std::move(s));
      add_format("pts");
    } catch (const IoError& e) {
      ds.skipped.push_back({r, e.what()});
    }
  }

  // A dlib imglab XML: the boxes of its images (each image's boxes taken from one XML only).
  void add_xml(const fs::path& f, const std::string& r) {
    std::string text;
    try {
      text = read_text(f);
    } catch (const IoError& e) {
      ds.skipped.push_back({r, e.what()});
      return;
    }
    if (text.find("<dataset") == std::string::npos) {
      ds.skipped.push_back({r, "unknown XML (not a dlib imglab dataset)"});
      return;
    }
    try {
      const auto images = parse_imglab(text, r);
      int kept = 0, dup = 0;
      for (const auto& im : images) {
        const fs::path img = fs::weakly_canonical(f.parent_path() / im.file);
        if (!inside(img, root)) {
          ds.skipped.push_back({r + ": " + printable_excerpt(im.file),
                                std::string("image named in the XML ") + kOutside});
          continue;
        }
        if (!fs::exists(img)) {
          ds.skipped.push_back(
              {r + ": " + printable_excerpt(im.file), "image named in the XML does not exist"});
          continue;
        }
        if (xml_boxes_of.count(img)) {
          ++dup;
          continue;
        }
        xml_boxes_of[img] = r;
        referenced.insert(img);
        int k = 0;
        for (const auto& b : im.boxes) {
          ++k;
          if (b.ignore) continue;
          FaceSample s;
          s.id = fs::relative(img, fs::weakly_canonical(dir)).generic_string() + "#" +
                 std::to_string(k);
          s.image = img;
          s.face_box = b.box;
          ds.faces.push_back(std::move(s));
          ++kept;
        }
      }
      if (dup > 0 && kept == 0)
        ds.skipped.push_back(
            {r, "duplicate: its " + std::to_string(dup) +
                    " images were already read from another XML (boxes kept once)"});
      add_format("imglab-xml");
    } catch (const IoError& e) {
      ds.skipped.push_back({r, e.what()});
    }
  }

  // A mouth-open CSV: one face a row, its image in images/ beside the CSV or beside it.
  void add_csv(const fs::path& f, const std::string& r) {
    try {
      std::vector<CsvProblem> problems;
      const auto rows = parse_mouth_open_csv(read_text(f), r, problems);
      for (const auto& p : problems)
        ds.skipped.push_back({r + ":" + std::to_string(p.line), p.reason});
      for (const auto& row : rows) {
        std::string why;
        const auto found = csv_image(f.parent_path(), row.filename, root, why);
        if (!found) {
          ds.skipped.push_back({r + ": " + printable_excerpt(row.filename), why});
          continue;
        }
        const fs::path& img = *found;
        FaceSample s;
        s.id = row.filename;
        s.image = img;
        s.landmarks = row.points;
        s.landmark_source = LandmarkSource::machine;
        s.face_box = landmark_box(row.points);
        s.mouth_open = row.mouth_open;
        s.mouth_open_from_label = true;
        // Selfie-style crops are named NNNNN_k.jpg; HELEN crops <helenid>_<face>_k.jpg.
        const std::string stem = fs::path(row.filename).stem().string();
        s.subset = is_selfie_name(stem) ? "selfie" : "helen";
        referenced.insert(fs::weakly_canonical(img));
        ds.faces.push_back(std::move(s));
      }
      add_format("mouth-open-csv");
    } catch (const IoError& e) {
      ds.skipped.push_back({r, e.what()});
    }
  }

  // After the annotations: counts the files that are none (images no annotation names, and
  // the others) and lists the formats seen.
  void finish(const std::vector<fs::path>& files) {
    for (const auto& f : files) {
      const std::string ext = lower(f.extension().string());
      if (ext == ".pts" || ext == ".xml" || ext == ".csv") continue;
      if (is_image_ext(ext)) {
        if (!referenced.count(fs::weakly_canonical(f))) ++ds.unannotated_images;
      } else {
        ++ds.other_files;
      }
    }
    ds.formats.assign(formats.begin(), formats.end());
  }

  void add_format(const std::string& f) { formats.insert(f); }

  Dataset& ds;
  const fs::path& dir;  // the folder as given
  const fs::path root;  // the folder, canonical
  std::set<std::string> formats;
  std::set<fs::path> referenced;                 // canonical image paths some annotation names
  std::map<fs::path, std::string> xml_boxes_of;  // image -> the XML whose boxes we kept
};

}  // namespace

Dataset load_dataset(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw IoError("dataset '" + dir.string() + "' is not a readable folder");
  Dataset ds;
  ds.root = dir;
  const fs::path root = fs::weakly_canonical(dir, ec);
  ds.name = fs::path(dir).lexically_normal().filename().string();
  if (ds.name.empty()) ds.name = fs::path(dir).lexically_normal().parent_path().filename().string();

  const std::vector<fs::path> files = files_under(dir);
  DatasetLoader load(ds, dir, root);
  for (const auto& f : files) {
    const std::string ext = lower(f.extension().string());
    const std::string r = rel(f, dir);
    if (ext == ".pts")
      load.add_pts(f, r);
    else if (ext == ".xml")
      load.add_xml(f, r);
    else if (ext == ".csv")
      load.add_csv(f, r);
  }
  load.finish(files);
  return ds;
}

std::string photo_key(const FaceSample& f) {
  // The file name part of the id (ids may carry folders: "images_and_pts/134212_1").
  const auto slash = f.id.find_last_of('/');
  const std::string name = slash == std::string::npos ? f.id : f.id.substr(slash + 1);
  const auto cut = name.find('_');
  return cut == std::string::npos ? name : name.substr(0, cut);
}

std::string face_annotation_problem(const FaceSample& s, cv::Size photo) {
  const cv::Rect2f& b = s.face_box;
  const double cx = b.x + b.width / 2.0, cy = b.y + b.height / 2.0;
  const double most = 2.0 * std::max(photo.width, photo.height);
  if (!std::isfinite(cx) || !std::isfinite(cy) || !(b.width > 0) || !(b.height > 0) || cx < 0 ||
      cy < 0 || cx > photo.width || cy > photo.height || b.width > most || b.height > most) {
    std::ostringstream m;
    m << "face box " << b.width << " x " << b.height << " at (" << b.x << ", " << b.y
      << ") does not fit the " << photo.width << " x " << photo.height << " photo";
    return m.str();
  }
  if (s.landmarks) {
    for (const cv::Point2f& p : *s.landmarks)
      if (!std::isfinite(p.x) || !std::isfinite(p.y)) return "a landmark is not a finite number";
    if (!(derive_points(*s.landmarks).iod_px >= 1.0))
      return "inter-ocular distance under a pixel (points 36 and 45, 0-based, coincide)";
  }
  return "";
}

int fold_of(const FaceSample& f, int n) {
  std::uint32_t h = 2166136261u;
  for (unsigned char c : photo_key(f)) h = (h ^ c) * 16777619u;
  return n > 0 ? static_cast<int>(h % static_cast<std::uint32_t>(n)) : 0;
}

std::pair<int, int> parse_fold(const std::string& text, const std::string& flag) {
  const auto slash = text.find('/');
  int k = -1, n = -1;
  try {
    if (slash != std::string::npos) {
      std::size_t a = 0, b = 0;
      k = std::stoi(text.substr(0, slash), &a);
      n = std::stoi(text.substr(slash + 1), &b);
      if (a != slash || b != text.size() - slash - 1) k = -1;
    }
  } catch (const std::exception&) {
    k = -1;
  }
  if (k < 0 || n < 2 || n > 100 || k >= n)
    throw UsageError(flag + " '" + text + "': expected K/N with 0 <= K < N, 2 <= N <= 100");
  return {k, n};
}

}  // namespace mealassist::eval
