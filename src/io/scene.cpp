// The synthetic stereo scene: the script's text format, pose interpolation, and a ray-casting
// renderer (a head ellipsoid carrying the drawn face as its texture, a wall, the arm's links
// and the spoon, lighting and sensor noise) through the calibration's two cameras.
#include "mealassist/io/scene.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <system_error>

#include "mealassist/common/error.hpp"
#include "mealassist/io/synthetic_face.hpp"
#include "mealassist/stereo/model.hpp"

namespace mealassist::io {

namespace detail {
// Generated at build time from scenes/*.scene (src/io/CMakeLists.txt).
struct BuiltinSceneText {
  const char* name;
  const char* text;
};
extern const BuiltinSceneText kBuiltinScenes[];
extern const std::size_t kBuiltinSceneCount;
}  // namespace detail

std::string_view to_string(SceneEventKind k) {
  switch (k) {
    case SceneEventKind::camera_stall:
      return "camera_stall";
    case SceneEventKind::frame_drop:
      return "frame_drop";
    case SceneEventKind::frame_corrupt:
      return "frame_corrupt";
    case SceneEventKind::servo_silence:
      return "servo_silence";
    case SceneEventKind::servo_garbage:
      return "servo_garbage";
    case SceneEventKind::estop:
      return "estop";
    case SceneEventKind::release:
      return "release";
  }
  return "unknown";
}

// ====================================================================== script parsing

namespace {

constexpr std::uintmax_t kMaxScriptBytes = 1u << 20;

std::string_view trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r");
  return s.substr(first, last - first + 1);
}

std::vector<std::string_view> split_words(std::string_view s) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r')) ++i;
    const std::size_t start = i;
    while (i < s.size() && s[i] != ' ' && s[i] != '\t' && s[i] != '\r') ++i;
    if (i > start) words.push_back(s.substr(start, i - start));
  }
  return words;
}

std::string in_quotes(std::string_view w) {
  std::string s(w.size() + 2, '\'');
  w.copy(s.data() + 1, w.size());
  return s;
}

std::string format_number(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

/// One numeric field of an `at` line.
struct FieldSpec {
  std::string_view word;
  double HeadPose::*member;
  double lo, hi;
  std::string_view unit;
};

constexpr std::array<FieldSpec, 8> kFields{{
    {"x", &HeadPose::mouth_x_mm, -500.0, 500.0, " mm"},
    {"y", &HeadPose::mouth_y_mm, -500.0, 500.0, " mm"},
    {"z", &HeadPose::mouth_z_mm, 200.0, 1500.0, " mm"},
    {"yaw", &HeadPose::yaw_deg, -80.0, 80.0, " deg"},
    {"pitch", &HeadPose::pitch_deg, -80.0, 80.0, " deg"},
    {"roll", &HeadPose::roll_deg, -80.0, 80.0, " deg"},
    {"open", &HeadPose::mouth_open, 0.0, 1.0, ""},
    {"light", &HeadPose::brightness, 0.3, 1.6, ""},
}};

enum class EventArg : std::uint8_t { none, duration, count, count_or_forever };

struct EventSpec {
  std::string_view word;
  SceneEventKind kind;
  EventArg arg;
};

constexpr std::array<EventSpec, 7> kEvents{{
    {"camera_stall", SceneEventKind::camera_stall, EventArg::duration},
    {"frame_drop", SceneEventKind::frame_drop, EventArg::count},
    {"frame_corrupt", SceneEventKind::frame_corrupt, EventArg::count},
    {"servo_silence", SceneEventKind::servo_silence, EventArg::count_or_forever},
    {"servo_garbage", SceneEventKind::servo_garbage, EventArg::count},
    {"estop", SceneEventKind::estop, EventArg::none},
    {"release", SceneEventKind::release, EventArg::none},
}};

constexpr int kMaxEventCount = 100000;
constexpr double kMaxStallS = 600.0;
constexpr double kMaxDurationS = 36000.0;

class ScriptParser {
 public:
  explicit ScriptParser(std::string origin) : origin_(std::move(origin)) {}
  void parse_line(int number, std::string_view text);
  SceneScript finish();

 private:
  [[noreturn]] void fail(const std::string& what) const { fail_at(line_, what); }
  [[noreturn]] void fail_at(int line, const std::string& what) const {
    throw ConfigError(origin_ + ":" + std::to_string(line) + ": " + what);
  }
  double number(std::string_view word, std::string_view what) const;
  double ranged(std::string_view word, std::string_view what, double lo, double hi,
                std::string_view unit) const;
  int integer(std::string_view word, std::string_view what) const;
  void parse_at(const std::vector<std::string_view>& w);
  void parse_event(const std::vector<std::string_view>& w);
  void parse_duration(const std::vector<std::string_view>& w);
  void parse_expect(std::string_view rest);
  double parse_time(const std::vector<std::string_view>& w, std::string_view keyword) const;

  std::string origin_;
  int line_ = 0;
  SceneScript s_;
  std::vector<int> key_lines_, event_lines_;
  int duration_line_ = 0;
};

double ScriptParser::number(std::string_view word, std::string_view what) const {
  std::string_view digits = word;
  if (!digits.empty() && digits.front() == '+') digits.remove_prefix(1);
  double v = 0.0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
  if (ec != std::errc() || end != digits.data() + digits.size() || !std::isfinite(v) ||
      digits.empty())
    fail("bad number " + in_quotes(word) + " for " + in_quotes(what));
  return v;
}

double ScriptParser::ranged(std::string_view word, std::string_view what, double lo, double hi,
                            std::string_view unit) const {
  const double v = number(word, what);
  if (v < lo || v > hi)
    fail(in_quotes(what) + " " + std::string(word) + " is out of range " + format_number(lo) +
         ".." + format_number(hi) + std::string(unit));
  return v;
}

int ScriptParser::integer(std::string_view word, std::string_view what) const {
  int v = 0;
  const auto [end, ec] = std::from_chars(word.data(), word.data() + word.size(), v);
  if (ec != std::errc() || end != word.data() + word.size() || word.empty())
    fail("bad whole number " + in_quotes(word) + " for " + in_quotes(what));
  return v;
}

double ScriptParser::parse_time(const std::vector<std::string_view>& w,
                                std::string_view keyword) const {
  if (w.size() < 2) fail(in_quotes(keyword) + " needs a time in seconds");
  return ranged(w[1], std::string(keyword) + " time", 0.0, kMaxDurationS, " s");
}

void ScriptParser::parse_at(const std::vector<std::string_view>& w) {
  const double t = parse_time(w, "at");
  if (!s_.keys.empty() && t < s_.keys.back().t_s)
    fail("time " + std::string(w[1]) + " goes backwards (the keyframe before is at " +
         format_number(s_.keys.back().t_s) + " s)");
  HeadKeyframe key{t, s_.keys.empty() ? HeadPose{} : s_.keys.back().pose};
  for (std::size_t i = 2; i < w.size(); ++i) {
    if (w[i] == "leave" || w[i] == "enter") {
      key.pose.present = w[i] == "enter";
      continue;
    }
    const auto spec = std::find_if(kFields.begin(), kFields.end(),
                                   [&](const FieldSpec& f) { return f.word == w[i]; });
    if (spec == kFields.end())
      fail("unknown word " + in_quotes(w[i]) +
           " after 'at' (expected x, y, z, yaw, pitch, roll, open, light, leave, enter)");
    if (i + 1 >= w.size()) fail(in_quotes(w[i]) + " needs a value");
    key.pose.*(spec->member) = ranged(w[i + 1], spec->word, spec->lo, spec->hi, spec->unit);
    ++i;
  }
  s_.keys.push_back(key);
  key_lines_.push_back(line_);
}

void ScriptParser::parse_event(const std::vector<std::string_view>& w) {
  SceneEvent e;
  e.t_s = parse_time(w, "event");
  if (!s_.events.empty() && e.t_s < s_.events.back().t_s)
    fail("time " + std::string(w[1]) + " goes backwards (the event before is at " +
         format_number(s_.events.back().t_s) + " s)");
  if (w.size() < 3) fail("'event' needs a kind after its time");
  const auto spec = std::find_if(kEvents.begin(), kEvents.end(),
                                 [&](const EventSpec& s) { return s.word == w[2]; });
  if (spec == kEvents.end())
    fail("unknown event " + in_quotes(w[2]) +
         " (expected camera_stall, frame_drop, frame_corrupt, servo_silence, servo_garbage, "
         "estop, release)");
  e.kind = spec->kind;
  const std::size_t args = spec->arg == EventArg::none ? 0 : 1;
  if (w.size() > 3 + args)
    fail("unexpected word " + in_quotes(w[3 + args]) + " after " + in_quotes(w[2]));
  if (spec->arg == EventArg::duration) {
    if (w.size() < 4) fail(in_quotes(w[2]) + " needs a duration in seconds");
    e.duration_s = number(w[3], w[2]);
    if (!(e.duration_s > 0.0 && e.duration_s <= kMaxStallS))
      fail(in_quotes(w[2]) + " duration " + std::string(w[3]) + " is out of range (0, 600] s");
  } else if (args == 1 && w.size() == 4) {
    e.count = integer(w[3], w[2]);
    const bool forever = spec->arg == EventArg::count_or_forever && e.count == -1;
    if (!forever && (e.count < 1 || e.count > kMaxEventCount))
      fail(in_quotes(w[2]) + " count " + std::string(w[3]) + " is out of range 1..100000" +
           (spec->arg == EventArg::count_or_forever ? " (or -1: until cleared)" : ""));
  }
  s_.events.push_back(e);
  event_lines_.push_back(line_);
}

void ScriptParser::parse_duration(const std::vector<std::string_view>& w) {
  if (duration_line_ != 0)
    fail("'duration' given twice (first on line " + std::to_string(duration_line_) + ")");
  if (w.size() != 2) fail("'duration' needs exactly one value in seconds");
  s_.duration_s = number(w[1], "duration");
  if (!(s_.duration_s > 0.0 && s_.duration_s <= kMaxDurationS))
    fail("'duration' " + std::string(w[1]) + " is out of range (0, 36000] s");
  duration_line_ = line_;
}

void ScriptParser::parse_expect(std::string_view rest) {
  const auto words = split_words(rest);
  if (words.empty()) fail("'expect' needs a key (e.g. 'expect bites 4')");
  const std::string_view value = trim(rest.substr(rest.find(words[0]) + words[0].size()));
  s_.expect.emplace_back(std::string(words[0]), std::string(value));
}

void ScriptParser::parse_line(int number, std::string_view text) {
  line_ = number;
  const auto hash = text.find('#');
  if (hash != std::string_view::npos) text = text.substr(0, hash);
  const auto words = split_words(text);
  if (words.empty()) return;
  const std::string_view rest = trim(text.substr(text.find(words[0]) + words[0].size()));
  if (words[0] == "name") {
    if (rest.empty()) fail("'name' needs a text");
    s_.name = std::string(rest);
  } else if (words[0] == "duration") {
    parse_duration(words);
  } else if (words[0] == "at") {
    parse_at(words);
  } else if (words[0] == "event") {
    parse_event(words);
  } else if (words[0] == "expect") {
    parse_expect(rest);
  } else {
    fail("unknown word " + in_quotes(words[0]) + " (expected name, duration, at, event, expect)");
  }
}

SceneScript ScriptParser::finish() {
  if (duration_line_ == 0) fail_at(std::max(1, line_), "the script has no 'duration' line");
  if (s_.keys.empty()) fail_at(std::max(1, line_), "the script has no keyframe ('at 0 ...')");
  if (s_.keys.front().t_s != 0.0)
    fail_at(key_lines_.front(), "the first keyframe must be at 0 (it is at " +
                                    format_number(s_.keys.front().t_s) + " s)");
  for (std::size_t i = 0; i < s_.keys.size(); ++i)
    if (s_.keys[i].t_s > s_.duration_s)
      fail_at(key_lines_[i], "keyframe at " + format_number(s_.keys[i].t_s) +
                                 " s lies after the duration " + format_number(s_.duration_s) +
                                 " s");
  for (std::size_t i = 0; i < s_.events.size(); ++i)
    if (s_.events[i].t_s > s_.duration_s)
      fail_at(event_lines_[i], "event at " + format_number(s_.events[i].t_s) +
                                   " s lies after the duration " + format_number(s_.duration_s) +
                                   " s");
  if (s_.name.empty()) s_.name = "unnamed";
  return std::move(s_);
}

}  // namespace

SceneScript parse_scene_script(const std::string& text, const std::string& origin) {
  ScriptParser parser(origin);
  std::size_t start = 0;
  int line = 0;
  while (start <= text.size()) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    parser.parse_line(++line, std::string_view(text).substr(start, end - start));
    start = end + 1;
  }
  return parser.finish();
}

SceneScript read_scene_script(const std::string& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status))
    throw IoError("scene script " + path + ": no such file");
  if (!std::filesystem::is_regular_file(status))
    throw IoError("scene script " + path + ": not a regular file");
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw IoError("scene script " + path + ": cannot read its size (" + ec.message() + ")");
  if (size > kMaxScriptBytes)
    throw IoError("scene script " + path + ": " + std::to_string(size) +
                  " bytes, more than the 1 MB a script may have");
  std::ifstream in(path, std::ios::binary);
  std::string text(static_cast<std::size_t>(size), '\0');
  if (!in || !in.read(text.data(), static_cast<std::streamsize>(size)))
    throw IoError("scene script " + path + ": cannot be read");
  return parse_scene_script(text, path);
}

SceneScript builtin_scene_script(const std::string& name) {
  if (name.rfind("soak:", 0) == 0) return soak_scene_script(name);
  for (std::size_t i = 0; i < detail::kBuiltinSceneCount; ++i)
    if (name == detail::kBuiltinScenes[i].name)
      return parse_scene_script(detail::kBuiltinScenes[i].text, "builtin:" + name);
  std::string known;
  for (const auto& n : builtin_scene_script_names()) known += (known.empty() ? "" : ", ") + n;
  throw ConfigError("no built-in scene script " + in_quotes(name) + " (built in: " + known + ")");
}

std::vector<std::string> builtin_scene_script_names() {
  std::vector<std::string> names;
  for (std::size_t i = 0; i < detail::kBuiltinSceneCount; ++i)
    names.emplace_back(detail::kBuiltinScenes[i].name);
  return names;
}

// ====================================================================== interpolation

HeadPose SceneScript::pose_at(double t_s) const {
  if (keys.empty()) return HeadPose{};
  const double t = std::clamp(std::isfinite(t_s) ? t_s : 0.0, 0.0, std::max(0.0, duration_s));
  const auto next = std::upper_bound(keys.begin(), keys.end(), t,
                                     [](double v, const HeadKeyframe& k) { return v < k.t_s; });
  if (next == keys.begin()) return keys.front().pose;
  const HeadKeyframe& a = *(next - 1);
  if (next == keys.end()) return a.pose;
  const HeadKeyframe& b = *next;
  const double f = (t - a.t_s) / (b.t_s - a.t_s);
  HeadPose p = a.pose;
  for (const FieldSpec& field : kFields)
    p.*(field.member) =
        a.pose.*(field.member) + f * (b.pose.*(field.member) - a.pose.*(field.member));
  return p;
}

// ====================================================================== geometry

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

struct V3 {
  double x = 0.0, y = 0.0, z = 0.0;
};
V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
V3 operator*(double k, V3 a) { return {k * a.x, k * a.y, k * a.z}; }
double dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
V3 cross(V3 a, V3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
double norm(V3 a) { return std::sqrt(dot(a, a)); }
V3 normalized(V3 a) {
  const double n = norm(a);
  return n > 0.0 ? (1.0 / n) * a : a;
}
V3 to_v3(const CameraPointMm& p) { return {p.x_mm, p.y_mm, p.z_mm}; }

/// Row-major 3x3 matrix.
struct M3 {
  std::array<double, 9> m{1, 0, 0, 0, 1, 0, 0, 0, 1};
};
V3 operator*(const M3& r, V3 v) {
  const auto& m = r.m;
  return {m[0] * v.x + m[1] * v.y + m[2] * v.z, m[3] * v.x + m[4] * v.y + m[5] * v.z,
          m[6] * v.x + m[7] * v.y + m[8] * v.z};
}
M3 operator*(const M3& a, const M3& b) {
  M3 r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      r.m[i * 3 + j] =
          a.m[i * 3] * b.m[j] + a.m[i * 3 + 1] * b.m[3 + j] + a.m[i * 3 + 2] * b.m[6 + j];
  return r;
}
M3 transposed(const M3& a) {
  const auto& m = a.m;
  return M3{{m[0], m[3], m[6], m[1], m[4], m[7], m[2], m[5], m[8]}};
}
M3 from_columns(V3 c0, V3 c1, V3 c2) {
  return M3{{c0.x, c1.x, c2.x, c0.y, c1.y, c2.y, c0.z, c1.z, c2.z}};
}
M3 rot_x(double a) {
  const double c = std::cos(a), s = std::sin(a);
  return M3{{1, 0, 0, 0, c, -s, 0, s, c}};
}
M3 rot_y(double a) {
  const double c = std::cos(a), s = std::sin(a);
  return M3{{c, 0, s, 0, 1, 0, -s, 0, c}};
}
M3 rot_z(double a) {
  const double c = std::cos(a), s = std::sin(a);
  return M3{{c, -s, 0, s, c, 0, 0, 0, 1}};
}

// ---------------------------------------------------------------------- the head's shape

/// The head in its own frame (origin at the ellipsoid's centre; x toward the person's right,
/// which is rig +X when the head is not turned; y up; z backward, rig +Z): an ellipsoid of
/// semi-axes (W/2, 0.65 W, 0.4 W) with the drawn face mapped orthographically onto its front
/// (z < 0). The mouth centre lies on the front surface where the drawn face has its mouth,
/// 0.27 of the face height below the centre (synthetic_face.cpp).
constexpr double kHeadHeightPerWidth = 1.3;
constexpr double kHeadDepthPerWidth = 0.8;
constexpr double kMouthBelowCentreFrac = 0.27;
/// Inner-lip gap / mouth width of the drawn mouth per unit of mouth_open: the dark interior is
/// 2 x 0.055 open of the face height high, the lips 2 x 0.18 of its width wide.
constexpr double kOpeningRatioPerOpen = 2.0 * 0.055 * kHeadHeightPerWidth / (2.0 * 0.18);
constexpr int kOpenLevels = 32;  // the texture is drawn at mouth_open = level / 32
constexpr int kTextureFaceWidthPx = 320;
constexpr double kWallZMm = 1200.0;

struct HeadShape {
  V3 semi_mm;   // ellipsoid semi-axes
  V3 mouth_mm;  // mouth centre, head frame
};

HeadShape head_shape(double width_mm) {
  HeadShape h;
  h.semi_mm = {width_mm / 2.0, kHeadHeightPerWidth * width_mm / 2.0,
               kHeadDepthPerWidth * width_mm / 2.0};
  const double y = -kMouthBelowCentreFrac * kHeadHeightPerWidth * width_mm;
  const double f = y / h.semi_mm.y;
  h.mouth_mm = {0.0, y, -h.semi_mm.z * std::sqrt(1.0 - f * f)};
  return h;
}

/// The head's orientation: yaw turns the face toward +X, pitch > 0 drops the chin, roll > 0
/// turns the face clockwise as the cameras see it. Applied about the mouth centre, which
/// stays where the pose puts it.
M3 head_rotation(const HeadPose& p) {
  return rot_y(-p.yaw_deg * kDeg) * rot_x(-p.pitch_deg * kDeg) * rot_z(p.roll_deg * kDeg);
}

int open_level(double mouth_open) {
  return std::clamp(static_cast<int>(std::lround(mouth_open * kOpenLevels)), 0, kOpenLevels);
}

// ---------------------------------------------------------------------- colours (RGB)

struct Colour {
  float r, g, b;
};
// Every colour off the head fails the skin rule (R <= G, or R < 1.5 B).
constexpr Colour kHair{34.0f, 31.0f, 32.0f};
constexpr Colour kLink{92.0f, 97.0f, 108.0f};
constexpr Colour kMetal{168.0f, 174.0f, 186.0f};
constexpr Rgb8 kFlatWall{70, 90, 120};

inline std::uint8_t to_byte(float v) {
  return static_cast<std::uint8_t>(std::clamp(v + 0.5f, 0.0f, 255.0f));
}
inline void put_bgr(std::uint8_t* px, float r, float g, float b) {
  px[0] = to_byte(b);
  px[1] = to_byte(g);
  px[2] = to_byte(r);
}

/// Direction toward the light, rig frame: from the cameras' side, a little above.
V3 light_direction_rig() { return normalized(V3{0.0, 0.25, -1.0}); }

}  // namespace

// ====================================================================== renderer parts

namespace {

/// One camera of the pair: where it is, how it looks, and its per-pixel rays.
struct ViewCamera {
  stereo::CameraIntrinsics intr;
  M3 cam_to_rig;  // camera frame (x right, y down, z forward) -> rig frame
  M3 rig_to_cam;
  V3 centre_rig;
  /// Per pixel (row-major), the undistorted ray (x, y, 1) in the camera frame as (x, y);
  /// NaN where the lens model does not invert (such pixels show the wall).
  std::vector<float> ray_xy;
  cv::Mat wall;      // the background at light 1, BGR
  cv::Mat wall_lit;  // the background at the current light
  double wall_gain = -1.0;
  /// Camera-frame depth (z) of the nearest surface drawn this frame (infinity: the wall).
  std::vector<float> depth;

  V3 to_cam(V3 p_rig) const { return rig_to_cam * (p_rig - centre_rig); }
  std::size_t pixels() const { return static_cast<std::size_t>(intr.width_px) * intr.height_px; }
};

ViewCamera make_view(const stereo::CameraIntrinsics& intr, const M3& cam_to_rig, V3 centre) {
  ViewCamera v;
  v.intr = intr;
  v.cam_to_rig = cam_to_rig;
  v.rig_to_cam = transposed(cam_to_rig);
  v.centre_rig = centre;
  v.ray_xy.resize(2 * v.pixels());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int y = 0; y < intr.height_px; ++y) {
    for (int x = 0; x < intr.width_px; ++x) {
      stereo::NormalizedPoint n;
      const bool ok = stereo::pixel_to_normalized(intr, {double(x), double(y)}, n);
      float* r = &v.ray_xy[2 * (static_cast<std::size_t>(y) * intr.width_px + x)];
      r[0] = ok ? static_cast<float>(n.x) : nan;
      r[1] = ok ? static_cast<float>(n.y) : nan;
    }
  }
  v.depth.assign(v.pixels(), std::numeric_limits<float>::infinity());
  return v;
}

/// Both cameras, left first, placed as stereo::PinholeStereoModel places them.
std::array<ViewCamera, 2> make_views(const stereo::StereoCalibration& calib) {
  const stereo::RigFrame f = stereo::rig_frame(calib);
  const M3 rig_from_left{f.R_rig_from_left};
  const M3 right_from_left{calib.R};
  const V3 origin{f.origin_left_mm[0], f.origin_left_mm[1], f.origin_left_mm[2]};
  const V3 t{calib.T_mm[0], calib.T_mm[1], calib.T_mm[2]};
  const V3 right_in_left = -1.0 * (transposed(right_from_left) * t);
  return {make_view(calib.left, rig_from_left, rig_from_left * (-1.0 * origin)),
          make_view(calib.right, rig_from_left * transposed(right_from_left),
                    rig_from_left * (right_in_left - origin))};
}

/// The camera-frame point's pixel, false when it is too near or behind the camera.
bool project_cam(const ViewCamera& v, V3 p_cam, double& x_px, double& y_px) {
  if (!(p_cam.z > 1.0)) return false;
  const stereo::PixelPoint px =
      stereo::normalized_to_pixel(v.intr, {p_cam.x / p_cam.z, p_cam.y / p_cam.z});
  x_px = px.x_px;
  y_px = px.y_px;
  return std::isfinite(x_px) && std::isfinite(y_px);
}

/// Pixel rectangle (clipped to the image) around the projections of camera-frame points; the
/// whole image when a point is too near the camera to project.
cv::Rect pixel_bounds(const ViewCamera& v, const V3* pts, std::size_t n, int margin_px) {
  const cv::Rect image(0, 0, v.intr.width_px, v.intr.height_px);
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  for (std::size_t i = 0; i < n; ++i) {
    double x = 0, y = 0;
    if (!project_cam(v, pts[i], x, y)) return image;
    x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
  }
  const double big = 1e6;
  x0 = std::clamp(x0, -big, big), y0 = std::clamp(y0, -big, big);
  x1 = std::clamp(x1, -big, big), y1 = std::clamp(y1, -big, big);
  const int ix0 = static_cast<int>(std::floor(x0)) - margin_px;
  const int iy0 = static_cast<int>(std::floor(y0)) - margin_px;
  const int ix1 = static_cast<int>(std::ceil(x1)) + margin_px;
  const int iy1 = static_cast<int>(std::ceil(y1)) + margin_px;
  return cv::Rect(ix0, iy0, ix1 - ix0 + 1, iy1 - iy0 + 1) & image;
}

// ---------------------------------------------------------------------- the wall

std::uint32_t hash2(int a, int b) {
  std::uint32_t h =
      static_cast<std::uint32_t>(a) * 0x9E3779B1u ^ static_cast<std::uint32_t>(b) * 0x85EBCA77u;
  h ^= h >> 15;
  h *= 0x2C1B3C6Du;
  h ^= h >> 12;
  return h;
}

/// Books on the shelf: colour of the book at x (mm), or false for a gap.
bool book_at(double x_mm, double y_above_shelf_mm, Colour& c) {
  static constexpr std::array<Colour, 5> kBooks{
      {{40, 62, 122}, {48, 98, 72}, {62, 64, 70}, {38, 88, 102}, {92, 96, 140}}};
  const int slot = static_cast<int>(std::floor(x_mm / 34.0));
  const std::uint32_t h = hash2(slot, 7);
  if (h % 7 == 0) return false;
  const double height_mm = 140.0 + static_cast<double>(h % 90);
  if (y_above_shelf_mm > height_mm) return false;
  c = kBooks[(h >> 8) % kBooks.size()];
  if (std::fmod(x_mm - slot * 34.0, 34.0) < 3.0) c = {28, 30, 36};  // the gap between spines
  return true;
}

/// The wall at rig (x, y) on the plane Z = kWallZMm: grey-blue tiles with grout, a shelf of
/// books above the head. Every colour fails the skin rule.
Colour wall_colour(double x_mm, double y_mm) {
  constexpr double kShelfTopMm = 215.0, kShelfBottomMm = 195.0;
  if (y_mm >= kShelfBottomMm && y_mm < kShelfTopMm) return {176, 181, 188};
  if (y_mm >= kShelfBottomMm - 14.0 && y_mm < kShelfBottomMm) return {70, 76, 88};  // its shadow
  Colour book{};
  if (y_mm >= kShelfTopMm && book_at(x_mm + 400.0, y_mm - kShelfTopMm, book)) return book;
  constexpr double kTileMm = 160.0, kGroutMm = 6.0;
  const double u = x_mm + 37.0, v = y_mm + 11.0;
  const double fu = u - kTileMm * std::floor(u / kTileMm),
               fv = v - kTileMm * std::floor(v / kTileMm);
  if (fu < kGroutMm || fv < kGroutMm) return {78, 86, 100};
  const std::uint32_t h =
      hash2(static_cast<int>(std::floor(u / kTileMm)), static_cast<int>(std::floor(v / kTileMm)));
  const float shift = static_cast<float>(h % 21) - 10.0f;
  const float blue = static_cast<float>((h >> 8) % 9);
  return {94.0f + shift, 108.0f + shift, 130.0f + shift + blue};
}

void render_wall(ViewCamera& v, bool textured) {
  v.wall.create(v.intr.height_px, v.intr.width_px, CV_8UC3);
  for (int y = 0; y < v.intr.height_px; ++y) {
    std::uint8_t* row = v.wall.ptr<std::uint8_t>(y);
    for (int x = 0; x < v.intr.width_px; ++x) {
      const float* r = &v.ray_xy[2 * (static_cast<std::size_t>(y) * v.intr.width_px + x)];
      Colour c{kFlatWall.r, kFlatWall.g, kFlatWall.b};
      if (textured && !std::isnan(r[0])) {
        const V3 d = v.cam_to_rig * V3{r[0], r[1], 1.0};
        if (d.z > 1e-6) {
          const double t = (kWallZMm - v.centre_rig.z) / d.z;
          c = wall_colour(v.centre_rig.x + t * d.x, v.centre_rig.y + t * d.y);
        }
      }
      put_bgr(row + 3 * x, c.r, c.g, c.b);
    }
  }
}

// ---------------------------------------------------------------------- the face texture

/// The drawn frontal face (synthetic_face.hpp) as the head's texture. Every mouth level is
/// drawn once, at construction; only its mouth region is kept and pasted in when the level
/// changes.
struct FaceTexture {
  cv::Mat bgr;
  cv::Rect mouth_rect;
  std::vector<cv::Mat> mouth_patches;  // per level 0..kOpenLevels
  int level = -1;
  float centre_x_px = 0, centre_y_px = 0, half_width_px = 0, half_height_px = 0;

  void build();
  void set_level(int l) {
    if (l == level) return;
    mouth_patches[static_cast<std::size_t>(l)].copyTo(bgr(mouth_rect));
    level = l;
  }
};

void FaceTexture::build() {
  const double w = kTextureFaceWidthPx, h = kHeadHeightPerWidth * w;
  const int cols = kTextureFaceWidthPx + 16, rows = static_cast<int>(std::lround(h)) + 16;
  SyntheticFaceParams p;
  p.centre_x_px = (cols - 1) / 2.0;
  p.centre_y_px = (rows - 1) / 2.0;
  p.face_width_px = w;
  centre_x_px = static_cast<float>(p.centre_x_px);
  centre_y_px = static_cast<float>(p.centre_y_px);
  half_width_px = static_cast<float>(w / 2.0);
  half_height_px = static_cast<float>(h / 2.0);
  const int x0 = static_cast<int>(std::floor(p.centre_x_px - 0.2 * w));
  const int y0 = static_cast<int>(std::floor(p.centre_y_px + 0.165 * h));
  const int x1 = static_cast<int>(std::ceil(p.centre_x_px + 0.2 * w));
  const int y1 = static_cast<int>(std::ceil(p.centre_y_px + 0.375 * h));
  mouth_rect = cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
  const cv::Scalar hair(kHair.b, kHair.g, kHair.r);
  mouth_patches.resize(kOpenLevels + 1);
  for (int l = 0; l <= kOpenLevels; ++l) {
    cv::Mat canvas(rows, cols, CV_8UC3, hair);
    p.mouth_open = static_cast<double>(l) / kOpenLevels;
    draw_synthetic_face(canvas, p);
    canvas(mouth_rect).copyTo(mouth_patches[static_cast<std::size_t>(l)]);
    if (l == 0) bgr = canvas;
  }
  level = 0;
}

/// Bilinear texture lookup (coordinates clamped to the texture).
inline void sample_bilinear(const cv::Mat& tex, float u, float v, float out_bgr[3]) {
  u = std::clamp(u, 0.0f, static_cast<float>(tex.cols) - 1.001f);
  v = std::clamp(v, 0.0f, static_cast<float>(tex.rows) - 1.001f);
  const int iu = static_cast<int>(u), iv = static_cast<int>(v);
  const float fu = u - static_cast<float>(iu), fv = v - static_cast<float>(iv);
  const std::uint8_t* p0 = tex.ptr<std::uint8_t>(iv) + 3 * iu;
  const std::uint8_t* p1 = p0 + tex.step[0];
  for (int c = 0; c < 3; ++c) {
    const float top = p0[c] + fu * (static_cast<float>(p0[c + 3]) - p0[c]);
    const float bottom = p1[c] + fu * (static_cast<float>(p1[c + 3]) - p1[c]);
    out_bgr[c] = top + fv * (bottom - top);
  }
}

// ---------------------------------------------------------------------- sensor noise

/// A tile of Gaussian noise (grey levels) longer than one image; each frame and view reads it
/// from its own offset, a hash of (seed, time, view).
struct NoiseTile {
  static constexpr std::size_t kSlack = 1u << 18;
  std::vector<std::int8_t> values;

  void build(std::size_t image_bytes, double sigma, std::uint32_t seed) {
    values.assign(sigma > 0.0 ? image_bytes + kSlack : 0, 0);
    cv::RNG rng(0x5CE5EEDull ^ (static_cast<std::uint64_t>(seed) << 20));
    for (auto& v : values)
      v = static_cast<std::int8_t>(std::clamp(std::lround(rng.gaussian(sigma)), -127L, 127L));
  }
  static std::size_t offset(std::uint32_t seed, double t_s, int view) {
    std::uint64_t h = static_cast<std::uint64_t>(std::llround(t_s * 1e6)) * 0x9E3779B97F4A7C15ull;
    h ^= (static_cast<std::uint64_t>(seed) << 32) ^ static_cast<std::uint64_t>(view + 1);
    h ^= h >> 31;
    h *= 0xBF58476D1CE4E5B9ull;
    h ^= h >> 29;
    return static_cast<std::size_t>(h % (kSlack + 1));
  }
  void apply(cv::Mat& img, std::size_t from) const {
    if (values.empty()) return;
    std::uint8_t* p = img.data;
    const std::int8_t* n = values.data() + from;
    const std::size_t count = img.total() * img.elemSize();
    for (std::size_t i = 0; i < count; ++i)
      p[i] = static_cast<std::uint8_t>(std::clamp(static_cast<int>(p[i]) + n[i], 0, 255));
  }
};

}  // namespace

// ====================================================================== ray casting

namespace {

/// An ellipsoid seen from one camera: the ray t (x, y, 1) of the camera frame meets the unit
/// sphere of the ellipsoid's body frame (body point / semi-axes) at q = o + t A (x, y, 1).
/// t is the camera-frame depth (z) of the hit.
struct EllipsoidInView {
  std::array<float, 9> a{};
  std::array<float, 3> o{};
  float oo_minus_1 = 0.0f;
  std::array<float, 3> inv_semi{};
  std::array<float, 3> light_body{};  // toward the light, body frame
  cv::Rect box;

  bool hit(float x, float y, float& t, float q[3]) const {
    const float d0 = a[0] * x + a[1] * y + a[2];
    const float d1 = a[3] * x + a[4] * y + a[5];
    const float d2 = a[6] * x + a[7] * y + a[8];
    const float aa = d0 * d0 + d1 * d1 + d2 * d2;
    const float b = o[0] * d0 + o[1] * d1 + o[2] * d2;
    const float disc = b * b - aa * oo_minus_1;
    if (disc < 0.0f) return false;
    t = (-b - std::sqrt(disc)) / aa;
    if (!(t > 0.0f)) return false;
    q[0] = o[0] + t * d0, q[1] = o[1] + t * d1, q[2] = o[2] + t * d2;
    return true;
  }
  /// max(0, n . light) at the unit-sphere point q.
  float lambert(const float q[3]) const {
    const float n0 = q[0] * inv_semi[0], n1 = q[1] * inv_semi[1], n2 = q[2] * inv_semi[2];
    const float len = std::sqrt(n0 * n0 + n1 * n1 + n2 * n2);
    const float c = (n0 * light_body[0] + n1 * light_body[1] + n2 * light_body[2]) / len;
    return std::max(0.0f, c);
  }
};

EllipsoidInView ellipsoid_in_view(const ViewCamera& v, const M3& body_to_rig, V3 centre_rig,
                                  V3 semi) {
  EllipsoidInView e;
  const M3 cam_from_body = v.rig_to_cam * body_to_rig;
  const M3 body_from_cam = transposed(cam_from_body);
  const V3 centre_cam = v.to_cam(centre_rig);
  const std::array<double, 3> s{semi.x, semi.y, semi.z};
  const V3 oc = body_from_cam * centre_cam;
  const std::array<double, 3> o{-oc.x / s[0], -oc.y / s[1], -oc.z / s[2]};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j)
      e.a[static_cast<std::size_t>(3 * i + j)] = static_cast<float>(
          body_from_cam.m[static_cast<std::size_t>(3 * i + j)] / s[static_cast<std::size_t>(i)]);
    e.o[static_cast<std::size_t>(i)] = static_cast<float>(o[static_cast<std::size_t>(i)]);
    e.inv_semi[static_cast<std::size_t>(i)] =
        static_cast<float>(1.0 / s[static_cast<std::size_t>(i)]);
  }
  e.oo_minus_1 = static_cast<float>(o[0] * o[0] + o[1] * o[1] + o[2] * o[2] - 1.0);
  const V3 light = transposed(body_to_rig) * light_direction_rig();
  e.light_body = {static_cast<float>(light.x), static_cast<float>(light.y),
                  static_cast<float>(light.z)};
  std::array<V3, 8> corners;
  for (std::size_t i = 0; i < corners.size(); ++i) {
    const V3 c{(i & 1) ? semi.x : -semi.x, (i & 2) ? semi.y : -semi.y, (i & 4) ? semi.z : -semi.z};
    corners[i] = centre_cam + cam_from_body * c;
  }
  e.box = pixel_bounds(v, corners.data(), corners.size(), 3);
  return e;
}

/// The head, its texture on the front (body z < 0) and hair behind, written where it is the
/// nearest surface; records its depth. The face is evenly lit (its drawn colours times the
/// light gain): shading across it made the learned alignment's closed-mouth points drift.
void draw_head(ViewCamera& v, const EllipsoidInView& e, const FaceTexture& tex, float gain,
               cv::Mat& out) {
  const int width = v.intr.width_px;
  for (int y = e.box.y; y < e.box.y + e.box.height; ++y) {
    const std::size_t row = static_cast<std::size_t>(y) * width;
    std::uint8_t* px = out.ptr<std::uint8_t>(y);
    for (int x = e.box.x; x < e.box.x + e.box.width; ++x) {
      const float* ray = &v.ray_xy[2 * (row + x)];
      float t = 0.0f, q[3];
      if (std::isnan(ray[0]) || !e.hit(ray[0], ray[1], t, q) || !(t < v.depth[row + x])) continue;
      v.depth[row + x] = t;
      const float shade = gain;
      std::uint8_t* p = px + 3 * x;
      if (q[2] < 0.0f) {
        float bgr[3];
        sample_bilinear(tex.bgr, tex.centre_x_px - q[0] * tex.half_width_px,
                        tex.centre_y_px - q[1] * tex.half_height_px, bgr);
        put_bgr(p, bgr[2] * shade, bgr[1] * shade, bgr[0] * shade);
      } else {
        put_bgr(p, kHair.r * shade, kHair.g * shade, kHair.b * shade);
      }
    }
  }
}

// ---------------------------------------------------------------------- arm and spoon

/// The drawn parts of the arm and the spoon, rig frame.
struct SpoonParts {
  static constexpr std::size_t kMaxCapsules = 4;
  std::array<V3, 2 * kMaxCapsules> ends{};
  std::array<double, kMaxCapsules> radius_mm{};
  std::array<bool, kMaxCapsules> metal{};
  std::size_t capsules = 0;
  M3 bowl_axes;  // columns: along the spoon, across it in the arm's plane, the plane's normal
  V3 bowl_centre;

  void add(V3 a, V3 b, double r, bool is_metal) {
    ends[2 * capsules] = a, ends[2 * capsules + 1] = b;
    radius_mm[capsules] = r, metal[capsules] = is_metal;
    ++capsules;
  }
};

constexpr double kLinkRadiusMm = 6.0, kHolderRadiusMm = 7.0, kHandleRadiusMm = 2.5;
constexpr double kBowlLengthMm = 35.0, kBowlWidthMm = 22.0, kBowlThicknessMm = 5.0;

/// Links base-elbow and elbow-wrist; on the last link a holder at the wrist, then the spoon's
/// handle to its bowl, whose front end is the tip.
SpoonParts spoon_parts(const SpoonPose& s) {
  if (s.points.size() != 4)
    throw ConfigError(
        "synthetic scene: a spoon pose needs 4 points (base, elbow, wrist, tip), got " +
        std::to_string(s.points.size()));
  const V3 base = to_v3(s.points[0]), elbow = to_v3(s.points[1]);
  const V3 wrist = to_v3(s.points[2]), tip = to_v3(s.points[3]);
  SpoonParts p;
  p.add(base, elbow, kLinkRadiusMm, false);
  p.add(elbow, wrist, kLinkRadiusMm, false);
  const double length = norm(tip - wrist);
  const V3 dir = length > 1e-9 ? (1.0 / length) * (tip - wrist) : V3{0, 0, 1};
  const double holder = std::min(30.0, 0.4 * length);
  p.add(wrist, wrist + holder * dir, kHolderRadiusMm, false);
  const double handle_end = length - 0.85 * kBowlLengthMm;
  if (handle_end > holder)
    p.add(wrist + holder * dir, wrist + handle_end * dir, kHandleRadiusMm, true);
  V3 normal = cross(elbow - base, tip - base);
  if (norm(normal) < 1e-6 * std::max(1.0, norm(elbow - base) * norm(tip - base)))
    normal = {0, 1, 0};
  normal = normalized(normal - dot(normal, dir) * dir);
  p.bowl_axes = from_columns(dir, cross(normal, dir), normal);
  p.bowl_centre = tip - (kBowlLengthMm / 2.0) * dir;
  return p;
}

/// A capsule (segment p0 -> p0 + ba, radius r), camera frame.
struct CapsuleInView {
  float p0[3], ba[3], baba, r;

  /// Depth of the ray t (x, y, 1)'s first hit, and the unit normal there.
  bool hit(float x, float y, float& t, float n[3]) const {
    const float rd[3] = {x, y, 1.0f}, oa[3] = {-p0[0], -p0[1], -p0[2]};
    const float dd = x * x + y * y + 1.0f;
    const float bard = ba[0] * rd[0] + ba[1] * rd[1] + ba[2];
    const float baoa = ba[0] * oa[0] + ba[1] * oa[1] + ba[2] * oa[2];
    const float rdoa = rd[0] * oa[0] + rd[1] * oa[1] + oa[2];
    const float oaoa = oa[0] * oa[0] + oa[1] * oa[1] + oa[2] * oa[2];
    const float a = baba * dd - bard * bard, b = baba * rdoa - baoa * bard;
    const float c = baba * oaoa - baoa * baoa - r * r * baba;
    const float h = b * b - a * c;
    if (h < 0.0f) return false;
    t = (-b - std::sqrt(h)) / a;
    const float along = baoa + t * bard;
    if (!(along > 0.0f && along < baba)) {
      const float cap = along <= 0.0f ? 0.0f : 1.0f;
      const float oc[3] = {oa[0] - cap * ba[0], oa[1] - cap * ba[1], oa[2] - cap * ba[2]};
      const float b2 = rd[0] * oc[0] + rd[1] * oc[1] + oc[2];
      const float h2 = b2 * b2 - dd * (oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2] - r * r);
      if (h2 <= 0.0f) return false;
      t = (-b2 - std::sqrt(h2)) / dd;
    }
    if (!(t > 0.0f)) return false;
    const float pa[3] = {t * rd[0] - p0[0], t * rd[1] - p0[1], t * rd[2] - p0[2]};
    const float k = std::clamp((pa[0] * ba[0] + pa[1] * ba[1] + pa[2] * ba[2]) / baba, 0.0f, 1.0f);
    for (int i = 0; i < 3; ++i) n[i] = (pa[i] - k * ba[i]) / r;
    return true;
  }
};

/// Matte grey for the links, metal (with a highlight) for the spoon; light is n . light.
inline void shade_part(std::uint8_t* p, float light, bool metal, float gain) {
  const float s = std::max(0.0f, light);
  if (!metal) {
    const float k = (0.4f + 0.6f * s) * gain;
    put_bgr(p, kLink.r * k, kLink.g * k, kLink.b * k);
    return;
  }
  float spec = s * s;
  spec *= spec, spec *= spec, spec *= spec;  // s^16
  const float k = (0.35f + 0.55f * s) * gain, add = 90.0f * spec * gain;
  put_bgr(p, kMetal.r * k + add, kMetal.g * k + add, kMetal.b * k + add);
}

struct PartStyle {
  bool metal = false;
  float gain = 1.0f;
  std::array<float, 3> light_cam{};
};

void draw_capsule_piece(ViewCamera& v, const CapsuleInView& c, const PartStyle& style,
                        cv::Mat& out) {
  const V3 a{c.p0[0], c.p0[1], c.p0[2]}, b{c.p0[0] + c.ba[0], c.p0[1] + c.ba[1], c.p0[2] + c.ba[2]};
  std::array<V3, 8> corners;
  for (std::size_t i = 0; i < corners.size(); ++i)
    corners[i] = {((i & 1) ? std::max(a.x, b.x) + c.r : std::min(a.x, b.x) - c.r),
                  ((i & 2) ? std::max(a.y, b.y) + c.r : std::min(a.y, b.y) - c.r),
                  ((i & 4) ? std::max(a.z, b.z) + c.r : std::min(a.z, b.z) - c.r)};
  const cv::Rect box = pixel_bounds(v, corners.data(), corners.size(), 2);
  const int width = v.intr.width_px;
  for (int y = box.y; y < box.y + box.height; ++y) {
    const std::size_t row = static_cast<std::size_t>(y) * width;
    std::uint8_t* px = out.ptr<std::uint8_t>(y);
    for (int x = box.x; x < box.x + box.width; ++x) {
      const float* ray = &v.ray_xy[2 * (row + x)];
      float t = 0.0f, n[3];
      if (std::isnan(ray[0]) || !c.hit(ray[0], ray[1], t, n) || !(t < v.depth[row + x])) continue;
      v.depth[row + x] = t;
      const auto& l = style.light_cam;
      shade_part(px + 3 * x, n[0] * l[0] + n[1] * l[1] + n[2] * l[2], style.metal, style.gain);
    }
  }
}

/// A capsule, in pieces of about 20 mm so that each piece's pixel box stays tight.
void draw_capsule(ViewCamera& v, V3 a_rig, V3 b_rig, double r, const PartStyle& style,
                  cv::Mat& out) {
  const V3 a = v.to_cam(a_rig), b = v.to_cam(b_rig);
  const int pieces = std::clamp(static_cast<int>(std::ceil(norm(b - a) / 20.0)), 1, 64);
  const V3 step = (1.0 / pieces) * (b - a);
  for (int i = 0; i < pieces; ++i) {
    const V3 p = a + static_cast<double>(i) * step;
    CapsuleInView c{
        {static_cast<float>(p.x), static_cast<float>(p.y), static_cast<float>(p.z)},
        {static_cast<float>(step.x), static_cast<float>(step.y), static_cast<float>(step.z)},
        static_cast<float>(std::max(1e-9, dot(step, step))),
        static_cast<float>(r)};
    draw_capsule_piece(v, c, style, out);
  }
}

void draw_bowl(ViewCamera& v, const SpoonParts& s, float gain, cv::Mat& out) {
  const EllipsoidInView e =
      ellipsoid_in_view(v, s.bowl_axes, s.bowl_centre,
                        {kBowlLengthMm / 2.0, kBowlWidthMm / 2.0, kBowlThicknessMm / 2.0});
  const int width = v.intr.width_px;
  for (int y = e.box.y; y < e.box.y + e.box.height; ++y) {
    const std::size_t row = static_cast<std::size_t>(y) * width;
    std::uint8_t* px = out.ptr<std::uint8_t>(y);
    for (int x = e.box.x; x < e.box.x + e.box.width; ++x) {
      const float* ray = &v.ray_xy[2 * (row + x)];
      float t = 0.0f, q[3];
      if (std::isnan(ray[0]) || !e.hit(ray[0], ray[1], t, q) || !(t < v.depth[row + x])) continue;
      v.depth[row + x] = t;
      shade_part(px + 3 * x, e.lambert(q), true, gain);
    }
  }
}

void draw_spoon(ViewCamera& v, const SpoonParts& s, float gain, cv::Mat& out) {
  const V3 light = v.rig_to_cam * light_direction_rig();
  PartStyle style;
  style.gain = gain;
  style.light_cam = {static_cast<float>(light.x), static_cast<float>(light.y),
                     static_cast<float>(light.z)};
  for (std::size_t i = 0; i < s.capsules; ++i) {
    style.metal = s.metal[i];
    draw_capsule(v, s.ends[2 * i], s.ends[2 * i + 1], s.radius_mm[i], style, out);
  }
  draw_bowl(v, s, gain, out);
}

}  // namespace

// ====================================================================== the scene

namespace {

SceneConfig validated(SceneConfig c) {
  const auto& l = c.calib.left;
  const auto& r = c.calib.right;
  if (l.width_px <= 0 || l.height_px <= 0 || l.width_px != r.width_px || l.height_px != r.height_px)
    throw ConfigError("synthetic scene: both cameras need the same, positive image size");
  const stereo::CalibrationProblem problem = stereo::check_calibration(c.calib);
  if (!problem.ok())
    throw ConfigError("synthetic scene: calibration " + problem.field + ": " + problem.what);
  if (!(std::isfinite(c.noise_sigma) && c.noise_sigma >= 0.0 && c.noise_sigma <= 50.0))
    throw ConfigError("synthetic scene: noise_sigma " + format_number(c.noise_sigma) +
                      " is out of range 0..50 grey levels");
  if (!(std::isfinite(c.face_width_mm) && c.face_width_mm >= 80.0 && c.face_width_mm <= 300.0))
    throw ConfigError("synthetic scene: face_width_mm " + format_number(c.face_width_mm) +
                      " is out of range 80..300 mm");
  return c;
}

}  // namespace

struct SyntheticScene::Impl {
  SceneScript script;
  SceneConfig config;
  stereo::PinholeStereoModel model;
  HeadShape head;
  std::array<ViewCamera, 2> views;
  FaceTexture texture;
  NoiseTile noise;
  cv::Mat gain_lut;

  Impl(SceneScript s, SceneConfig c)
      : script(std::move(s)),
        config(validated(std::move(c))),
        model(config.calib),
        head(head_shape(config.face_width_mm)),
        views(make_views(config.calib)),
        gain_lut(1, 256, CV_8U) {
    for (auto& v : views) render_wall(v, config.background);
    texture.build();
    noise.build(views[0].pixels() * 3, config.noise_sigma, config.seed);
  }

  void light_wall(ViewCamera& v, double gain) {
    const double g = std::round(gain * 64.0) / 64.0;
    if (g == v.wall_gain) return;
    for (int i = 0; i < 256; ++i)
      gain_lut.at<std::uint8_t>(i) =
          static_cast<std::uint8_t>(std::clamp(std::lround(i * g), 0L, 255L));
    cv::LUT(v.wall, gain_lut, v.wall_lit);
    v.wall_gain = g;
  }

  void render_view(int index, double t_s, const HeadPose& pose, const SpoonParts* spoon,
                   cv::Mat& out) {
    ViewCamera& v = views[static_cast<std::size_t>(index)];
    light_wall(v, pose.brightness);
    v.wall_lit.copyTo(out);
    std::fill(v.depth.begin(), v.depth.end(), std::numeric_limits<float>::infinity());
    const auto gain = static_cast<float>(pose.brightness);
    if (pose.present) {
      const M3 r = head_rotation(pose);
      const V3 centre = V3{pose.mouth_x_mm, pose.mouth_y_mm, pose.mouth_z_mm} - r * head.mouth_mm;
      draw_head(v, ellipsoid_in_view(v, r, centre, head.semi_mm), texture, gain, out);
    }
    if (spoon != nullptr) draw_spoon(v, *spoon, gain, out);
    noise.apply(out, NoiseTile::offset(config.seed, t_s, index));
  }
};

SyntheticScene::SyntheticScene(SceneScript script, SceneConfig config)
    : impl_(std::make_shared<Impl>(std::move(script), std::move(config))) {}

const SceneScript& SyntheticScene::script() const { return impl_->script; }
const SceneConfig& SyntheticScene::config() const { return impl_->config; }
cv::Size SyntheticScene::image_size() const {
  return {impl_->config.calib.left.width_px, impl_->config.calib.left.height_px};
}

SceneTruth SyntheticScene::truth_at(double t_s) const {
  SceneTruth t;
  t.t_s = t_s;
  t.pose = impl_->script.pose_at(t_s);
  t.mouth_rig_mm = {t.pose.mouth_x_mm, t.pose.mouth_y_mm, t.pose.mouth_z_mm};
  t.mouth_px = impl_->model.project(t.mouth_rig_mm);
  t.opening_ratio = kOpeningRatioPerOpen * open_level(t.pose.mouth_open) / kOpenLevels;
  t.mouth_open = t.pose.mouth_open >= kSyntheticMouthOpenFrom;
  // Visible: present, the mouth inside both images and its surface facing both cameras.
  const V3 mouth = to_v3(t.mouth_rig_mm);
  const HeadShape& h = impl_->head;
  const V3 n_head{h.mouth_mm.x / (h.semi_mm.x * h.semi_mm.x),
                  h.mouth_mm.y / (h.semi_mm.y * h.semi_mm.y),
                  h.mouth_mm.z / (h.semi_mm.z * h.semi_mm.z)};
  const V3 normal = head_rotation(t.pose) * n_head;
  bool facing = true;
  for (const auto& v : impl_->views) facing = facing && dot(normal, v.centre_rig - mouth) > 0.0;
  t.face_visible = t.pose.present && t.mouth_px.visible && facing &&
                   stereo::inside_image(impl_->config.calib.left, t.mouth_px.left) &&
                   stereo::inside_image(impl_->config.calib.right, t.mouth_px.right);
  return t;
}

SceneTruth SyntheticScene::render(double t_s, const SpoonPose& spoon, cv::Mat& left,
                                  cv::Mat& right) {
  const SceneTruth truth = truth_at(t_s);
  const cv::Size size = image_size();
  for (cv::Mat* m : {&left, &right})
    if (m->size() != size || m->type() != CV_8UC3 || !m->isContinuous())
      *m = cv::Mat(size, CV_8UC3);
  impl_->texture.set_level(open_level(truth.pose.mouth_open));
  SpoonParts parts;
  if (spoon.present) parts = spoon_parts(spoon);
  const SpoonParts* drawn = spoon.present ? &parts : nullptr;
  impl_->render_view(0, t_s, truth.pose, drawn, left);
  impl_->render_view(1, t_s, truth.pose, drawn, right);
  return truth;
}

}  // namespace mealassist::io
