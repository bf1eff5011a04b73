// Recordings of a run: the writer thread and the replaying source (recording.hpp).
#include "mealassist/io/recording.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "mealassist/common/error.hpp"
#include "mealassist/io/checked_file.hpp"
#include "mealassist/io/image_file.hpp"

namespace mealassist::io {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kIndexHeader =
    "# "
    "index,t_s,corrupt,has_truth,face_visible,mouth_open,opening,mouth_x_mm,mouth_y_mm,mouth_z_mm,"
    "pitch_deg";
constexpr std::size_t kMaxManifestBytes = 1 << 20;

double steady_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

std::string frame_name(std::int64_t index, char view) {
  char b[48];
  std::snprintf(b, sizeof b, "%06lld_%c.png", static_cast<long long>(index), view);
  return b;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return b;
}

// Writes bytes to path (created or replaced), checking every step: "" or what failed.
std::string write_file(const fs::path& path, const void* data, std::size_t n) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return path.string() + ": cannot be created (" + std::strerror(errno) + ")";
  const std::size_t put = n ? std::fwrite(data, 1, n, f) : 0;
  int err = put == n ? 0 : errno;
  if (std::fflush(f) != 0 && !err) err = errno;
  if (std::fclose(f) != 0 && !err) err = errno;
  if (put != n || err)
    return path.string() + ": cannot be written (" + std::strerror(err ? err : EIO) + ")";
  return "";
}

}  // namespace

// ---- index lines ----
std::string recording_index_line(std::int64_t index, double t_s, bool corrupt, bool has_truth,
                                 const SceneTruth& tr) {
  char b[320];
  std::snprintf(b, sizeof b, "%lld,%.17g,%d,%d,%d,%d,%.17g,%.17g,%.17g,%.17g,%.17g",
                static_cast<long long>(index), t_s, corrupt ? 1 : 0, has_truth ? 1 : 0,
                tr.face_visible ? 1 : 0, tr.mouth_open ? 1 : 0, tr.opening_ratio,
                tr.mouth_rig_mm.x_mm, tr.mouth_rig_mm.y_mm, tr.mouth_rig_mm.z_mm,
                tr.pose.pitch_deg);
  return b;
}

bool parse_recording_index_line(const std::string& line, std::int64_t& index, double& t_s,
                                bool& corrupt, bool& has_truth, SceneTruth& tr) {
  std::vector<std::string> f;
  std::stringstream ss(line);
  std::string item;
  while (std::getline(ss, item, ',')) f.push_back(item);
  if (f.size() != 11) return false;
  try {
    std::size_t used = 0;
    const long long idx = std::stoll(f[0], &used);
    if (used != f[0].size() || idx < 0) return false;
    double v[7];
    const int flags[4] = {std::stoi(f[2]), std::stoi(f[3]), std::stoi(f[4]), std::stoi(f[5])};
    for (int k = 0; k < 4; ++k)
      if (flags[k] != 0 && flags[k] != 1) return false;
    for (int k = 0; k < 5; ++k) {
      v[k] = std::stod(f[static_cast<std::size_t>(6 + k)], &used);
      if (used != f[static_cast<std::size_t>(6 + k)].size()) return false;
    }
    v[5] = std::stod(f[1], &used);
    if (used != f[1].size() || !std::isfinite(v[5])) return false;
    index = idx;
    t_s = v[5];
    corrupt = flags[0] == 1;
    has_truth = flags[1] == 1;
    tr = SceneTruth{};
    tr.t_s = t_s;
    tr.face_visible = flags[2] == 1;
    tr.mouth_open = flags[3] == 1;
    tr.opening_ratio = v[0];
    tr.mouth_rig_mm = {v[1], v[2], v[3]};
    tr.pose.pitch_deg = v[4];
    tr.pose.mouth_x_mm = v[1];
    tr.pose.mouth_y_mm = v[2];
    tr.pose.mouth_z_mm = v[3];
    tr.pose.present = tr.face_visible;
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

// ---- the writer ----
RecordingWriter::RecordingWriter(RecordingWriterOptions o) : options_(std::move(o)) {
  if (options_.slots < 2 || options_.slots > 256)
    throw ConfigError("recording: slots must be 2..256");
  if (options_.png_compression < 0 || options_.png_compression > 9)
    throw ConfigError("recording: png_compression must be 0..9");
  if (options_.threads < 1 || options_.threads > 4)
    throw ConfigError("recording: threads must be 1..4");
  std::error_code ec;
  fs::create_directories(fs::path(options_.dir) / "frames", ec);
  if (ec)
    throw IoError(options_.dir + ": the recording folder cannot be created (" + ec.message() + ")");
  if (fs::exists(fs::path(options_.dir) / "frames.csv", ec))
    throw IoError(options_.dir +
                  ": holds a recording already (frames.csv); give an empty or new folder");
  write_manifest(false, status_);
  index_ = std::fopen((fs::path(options_.dir) / "frames.csv").c_str(), "wb");
  if (!index_ || std::fprintf(index_, "%s\n", kIndexHeader) < 0 || std::fflush(index_) != 0) {
    const std::string why = std::strerror(errno);
    if (index_) std::fclose(index_);
    index_ = nullptr;
    throw IoError(options_.dir + "/frames.csv: cannot be written (" + why + ")");
  }
  slots_.resize(static_cast<std::size_t>(options_.slots));
  for (std::size_t i = slots_.size(); i-- > 0;) free_.push_back(i);
  for (int k = 0; k < options_.threads; ++k) threads_.emplace_back([this] { loop(); });
}

RecordingWriter::~RecordingWriter() { finish(); }

bool RecordingWriter::push(const StereoFrame& f) {
  std::size_t slot;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    if (finished_) return false;
    ++status_.pushed;
    if (free_.empty() && options_.wait_when_full)
      cv_free_.wait(lock, [this] { return !free_.empty() || done_; });
    if (free_.empty()) {
      ++status_.dropped;
      return false;
    }
    slot = free_.back();
    free_.pop_back();
  }
  // The slot is this thread's until it is queued: copy outside the lock (the buffers are
  // reused, so a warm writer allocates nothing here).
  Slot& s = slots_[slot];
  f.left.copyTo(s.left);
  f.right.copyTo(s.right);
  s.t_s = f.t_s;
  s.index = f.index;
  s.corrupt = f.corrupt;
  s.has_truth = f.has_truth;
  s.truth = f.truth;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    queue_.push_back(slot);
  }
  cv_.notify_one();
  return true;
}

bool RecordingWriter::take_error(std::string& message) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (pending_error_.empty()) return false;
  message = std::exchange(pending_error_, std::string());
  return true;
}

RecordingStatus RecordingWriter::status() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return status_;
}

void RecordingWriter::note_error(const std::string& why) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++status_.write_errors;
  if (status_.first_error.empty()) status_.first_error = why;
  const double now = steady_s();
  if (now - last_error_report_s_ >= 1.0) {
    last_error_report_s_ = now;
    pending_error_ = why;
  }
}

bool RecordingWriter::write_slot(const Slot& s, std::string& why) {
  // Huffman-only coding after PNG's filters: on camera-like images about as small as zlib's
  // level 1 with string matching, and faster (docs/recording.md).
  const std::vector<int> params{cv::IMWRITE_PNG_COMPRESSION, options_.png_compression,
                                cv::IMWRITE_PNG_STRATEGY, cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY};
  std::vector<uchar> buf;
  std::int64_t bytes = 0;
  for (char view : {'L', 'R'}) {
    const cv::Mat& m = view == 'L' ? s.left : s.right;
    const fs::path path = fs::path(options_.dir) / "frames" / frame_name(s.index, view);
    try {
      if (!cv::imencode(".png", m, buf, params)) {
        why = path.string() + ": the PNG encoder failed";
        return false;
      }
    } catch (const cv::Exception& e) {
      why = path.string() + ": the PNG encoder failed (" + e.what() + ")";
      return false;
    }
    why = write_file(path, buf.data(), buf.size());
    if (!why.empty()) return false;
    bytes += static_cast<std::int64_t>(buf.size());
  }
  // Indexed only once both files are complete: a cut-off recording never indexes a partial PNG.
  const std::string line =
      recording_index_line(s.index, s.t_s, s.corrupt, s.has_truth, s.truth) + "\n";
  {
    std::lock_guard<std::mutex> lock(index_mutex_);
    if (std::fputs(line.c_str(), index_) < 0 || std::fflush(index_) != 0) {
      why = options_.dir + "/frames.csv: cannot be written (" + std::strerror(errno) + ")";
      std::clearerr(index_);
      return false;
    }
  }
  std::lock_guard<std::mutex> lock(mutex_);
  status_.bytes += bytes;
  return true;
}

void RecordingWriter::loop() {
  setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), 10);  // below the loop
  for (;;) {
    std::size_t slot;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [this] { return done_ || !queue_.empty(); });
      if (queue_.empty()) return;
      slot = queue_.front();
      queue_.pop_front();
    }
    std::string why;
    const bool ok = write_slot(slots_[slot], why);
    if (!ok) note_error(why);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (ok) ++status_.written;
      free_.push_back(slot);
    }
    cv_free_.notify_one();
  }
}

RecordingStatus RecordingWriter::finish() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (finished_) return status_;
    finished_ = true;
    done_ = true;
  }
  cv_.notify_all();
  cv_free_.notify_all();
  for (std::thread& t : threads_)
    if (t.joinable()) t.join();
  if (index_) {
    std::fclose(index_);
    index_ = nullptr;
  }
  const RecordingStatus st = status();
  write_manifest(true, st);
  return st;
}

void RecordingWriter::write_manifest(bool complete, const RecordingStatus& st) {
  json j{{"format", kRecordingFormat},
         {"version", kRecordingVersion},
         {"created_utc", utc_now()},
         {"source", options_.source},
         {"live", options_.live},
         {"width_px", options_.size.width},
         {"height_px", options_.size.height},
         {"period_s", options_.period_s},
         {"frames", "frames/NNNNNN_L.png, frames/NNNNNN_R.png (NNNNNN: the source's frame number)"},
         {"index", "frames.csv"},
         {"png_compression", options_.png_compression},
         {"complete", complete}};
  if (complete) {
    j["pairs_pushed"] = st.pushed;
    j["pairs_written"] = st.written;
    j["pairs_dropped"] = st.dropped;
    j["write_errors"] = st.write_errors;
    j["first_error"] = st.first_error;
    j["png_bytes"] = st.bytes;
  }
  const std::string text = j.dump(2) + "\n";
  const fs::path final_path = fs::path(options_.dir) / "recording.json";
  const fs::path tmp = fs::path(options_.dir) / "recording.json.tmp";
  std::string why = write_file(tmp, text.data(), text.size());
  std::error_code ec;
  if (why.empty()) {
    fs::rename(tmp, final_path, ec);
    if (ec) why = final_path.string() + ": cannot be written (" + ec.message() + ")";
  } else {
    fs::remove(tmp, ec);
  }
  if (why.empty()) return;
  if (!complete) throw IoError(why);
  note_error(why);
}

// ---- reading ----
RecordingInfo read_recording_info(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw IoError(dir + ": not a folder (give the folder `mealassist run --record` wrote)");
  const fs::path manifest = fs::path(dir) / "recording.json";
  if (!fs::exists(manifest, ec))
    throw IoError(dir + ": not a mealassist recording (no recording.json)");
  json j;
  try {
    j = json::parse(read_regular_text(manifest.string(), "recording manifest", kMaxManifestBytes));
  } catch (const IoError& e) {
    throw IoError(std::string(e.what()));
  } catch (const json::exception& e) {
    throw IoError(manifest.string() + ": not a readable recording manifest (" + e.what() + ")");
  }
  RecordingInfo info;
  info.dir = dir;
  try {
    if (!j.is_object() || j.value("format", std::string()) != kRecordingFormat)
      throw IoError(manifest.string() + ": not a mealassist recording manifest (format is not \"" +
                    kRecordingFormat + "\")");
    const int version = j.at("version").get<int>();
    if (version != kRecordingVersion)
      throw IoError(manifest.string() + ": recording format version " + std::to_string(version) +
                    ", this program reads version " + std::to_string(kRecordingVersion));
    info.source = j.value("source", std::string());
    info.live = j.value("live", false);
    info.width_px = j.at("width_px").get<int>();
    info.height_px = j.at("height_px").get<int>();
    info.period_s = j.at("period_s").get<double>();
    info.complete = j.value("complete", false);
    info.pairs_written = j.value("pairs_written", -1);
    info.pairs_dropped = j.value("pairs_dropped", -1);
    info.write_errors = j.value("write_errors", -1);
  } catch (const json::exception& e) {
    throw IoError(manifest.string() + ": a field is missing or of the wrong type (" + e.what() +
                  ")");
  }
  if (info.width_px < 16 || info.width_px > 8192 || info.height_px < 16 || info.height_px > 8192)
    throw IoError(manifest.string() + ": image size " + std::to_string(info.width_px) + "x" +
                  std::to_string(info.height_px) + " is out of range");
  if (!(info.period_s > 1e-4 && info.period_s < 10.0))
    throw IoError(manifest.string() + ": period_s out of range (0.0001..10)");
  return info;
}

RecordingSource::RecordingSource(const std::string& dir) : info_(read_recording_info(dir)) {
  const fs::path index = fs::path(dir) / "frames.csv";
  std::error_code ec;
  if (!fs::is_regular_file(index, ec))
    throw IoError(dir + ": the recording has no index (frames.csv)");
  std::ifstream in(index, std::ios::binary);
  if (!in) throw IoError(index.string() + ": cannot be read");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::size_t pos = 0, line_no = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    ++line_no;
    if (nl == std::string::npos) {
      index_note_ = "the index ends inside line " + std::to_string(line_no) +
                    " (cut off while being written)";
      break;
    }
    const std::string line = text.substr(pos, nl - pos);
    pos = nl + 1;
    if (line.empty() || line[0] == '#') continue;
    Entry e;
    if (!parse_recording_index_line(line, e.index, e.t_s, e.corrupt, e.has_truth, e.truth)) {
      index_note_ = "index line " + std::to_string(line_no) + " is not a complete entry";
      break;
    }
    entries_.push_back(e);
  }
  // The writer threads append as they finish: put the pairs back in frame order. A frame
  // number twice, or time going back with the frame number, is no index this program wrote.
  std::stable_sort(entries_.begin(), entries_.end(),
                   [](const Entry& a, const Entry& b) { return a.index < b.index; });
  for (std::size_t k = 1; k < entries_.size(); ++k) {
    if (entries_[k].index == entries_[k - 1].index || entries_[k].t_s < entries_[k - 1].t_s) {
      index_note_ = "the index holds frame " + std::to_string(entries_[k].index) +
                    (entries_[k].index == entries_[k - 1].index
                         ? " twice"
                         : " earlier in time than frame " + std::to_string(entries_[k - 1].index));
      entries_.resize(k);
      break;
    }
  }
  if (entries_.empty())
    throw IoError(dir + ": the recording holds no complete frame pair" +
                  (index_note_.empty() ? std::string() : " (" + index_note_ + ")"));
  // A recording whose first pair cannot be read is no recording to replay.
  for (char view : {'L', 'R'}) {
    std::string why;
    const cv::Mat m = try_load_image_bgr(frame_path(entries_[0].index, view), why);
    if (m.empty())
      throw IoError(dir + ": the first recorded pair cannot be read (" +
                    frame_path(entries_[0].index, view) + ": " + why + ")");
    if (m.cols != info_.width_px || m.rows != info_.height_px)
      throw IoError(frame_path(entries_[0].index, view) + ": " + std::to_string(m.cols) + "x" +
                    std::to_string(m.rows) + ", the manifest says " +
                    std::to_string(info_.width_px) + "x" + std::to_string(info_.height_px));
  }
}

std::string RecordingSource::describe() const {
  return "recording " + info_.dir +
         (info_.source.empty() ? std::string() : " (" + info_.source + ")");
}

std::string RecordingSource::frame_path(std::int64_t index, char view) const {
  return (fs::path(info_.dir) / "frames" / frame_name(index, view)).string();
}

void RecordingSource::stop(const std::string& why) {
  char when[160];
  if (last_index_ >= 0)
    std::snprintf(when, sizeof when,
                  "; replayed up to frame %lld at %.3f s (%zu of %zu indexed pairs)",
                  static_cast<long long>(last_index_), last_t_, returned_, entries_.size());
  else
    std::snprintf(when, sizeof when, "; no pair replayed");
  end_note_ = why + when;
}

bool RecordingSource::next(StereoFrame& out) {
  if (next_ >= entries_.size()) {
    if (end_note_.empty()) {
      std::string why = index_note_;
      if (why.empty() && !info_.complete)
        why = "the recording was not closed (cut off while being written)";
      if (!why.empty()) {
        ++next_;
        stop(why);
      }
    }
    return false;
  }
  const Entry& e = entries_[next_++];
  std::string why_l, why_r;
  cv::Mat l = try_load_image_bgr(frame_path(e.index, 'L'), why_l);
  cv::Mat r = l.empty() ? cv::Mat() : try_load_image_bgr(frame_path(e.index, 'R'), why_r);
  const cv::Size want = size();
  std::string why;
  if (l.empty())
    why = frame_path(e.index, 'L') + ": " + why_l;
  else if (r.empty())
    why = frame_path(e.index, 'R') + ": " + why_r;
  else if (l.size() != want || r.size() != want || l.type() != CV_8UC3 || r.type() != CV_8UC3)
    why = "frame " + std::to_string(e.index) + " is not " + std::to_string(want.width) + "x" +
          std::to_string(want.height) + " colour";
  if (!why.empty()) {
    stop(why);
    next_ = entries_.size() + 1;  // the end
    return false;
  }
  out.left = std::move(l);
  out.right = std::move(r);
  out.t_s = e.t_s;
  out.index = e.index;
  out.corrupt = e.corrupt;
  out.has_truth = e.has_truth;
  out.truth = e.truth;
  last_index_ = e.index;
  last_t_ = e.t_s;
  ++returned_;
  return true;
}

}  // namespace mealassist::io
