#include "mealassist/app/run_config.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "mealassist/common/error.hpp"
#include "mealassist/io/checked_file.hpp"
#include "mealassist/stereo/model.hpp"

namespace mealassist::app {

namespace {

constexpr std::uintmax_t kMaxConfigBytes = 256 * 1024;

enum class Kind { number, integer, boolean, text, choice, int_list };

// One key: how to read it into a RunConfig and how to print its default.
struct KeyDef {
  const char* key;
  Kind kind;
  const char* unit;
  double lo, hi;        // number / integer / int_list items
  const char* choices;  // choice: "a|b|c"
  const char* doc;
  std::function<double&(RunConfig&)> num;
  std::function<int&(RunConfig&)> integer;
  std::function<bool&(RunConfig&)> flag;
  std::function<std::string&(RunConfig&)> text;
  std::function<std::vector<int>&(RunConfig&)> list;
};

KeyDef num(const char* key, const char* unit, double lo, double hi, const char* doc,
           std::function<double&(RunConfig&)> f) {
  KeyDef k{key, Kind::number, unit, lo, hi, "", doc, std::move(f), {}, {}, {}, {}};
  return k;
}
KeyDef integer(const char* key, const char* unit, double lo, double hi, const char* doc,
               std::function<int&(RunConfig&)> f) {
  KeyDef k{key, Kind::integer, unit, lo, hi, "", doc, {}, std::move(f), {}, {}, {}};
  return k;
}
KeyDef flag(const char* key, const char* doc, std::function<bool&(RunConfig&)> f) {
  KeyDef k{key, Kind::boolean, "", 0, 1, "", doc, {}, {}, std::move(f), {}, {}};
  return k;
}
KeyDef text(const char* key, const char* doc, std::function<std::string&(RunConfig&)> f) {
  KeyDef k{key, Kind::text, "", 0, 0, "", doc, {}, {}, {}, std::move(f), {}};
  return k;
}
KeyDef choice(const char* key, const char* choices, const char* doc,
              std::function<std::string&(RunConfig&)> f) {
  KeyDef k{key, Kind::choice, "", 0, 0, choices, doc, {}, {}, {}, std::move(f), {}};
  return k;
}

#define FIELD(type, expr) [](RunConfig& c) -> type& { return expr; }

// long function: one flat table of every key, in the order of --print-config and the docs
std::vector<KeyDef> make_keys() {
  std::vector<KeyDef> k;
  // [run]
  k.push_back(text("run.scene",
                   "built-in scene script (see `mealassist run --list-scenes`) or a .scene file; "
                   "used when camera.left/right are empty",
                   FIELD(std::string, c.scene)));
  k.push_back(flag("run.realtime",
                   "pace the scene and files at their frame rate (false: as fast as the machine "
                   "goes, on simulated time)",
                   FIELD(bool, c.realtime)));
  k.push_back(num("run.fps", "Hz", 1, 120, "frame rate of the scene and of image folders",
                  FIELD(double, c.fps)));
  k.push_back(text("run.out_dir", "folder for the summary, event log and video",
                   FIELD(std::string, c.out_dir)));
  k.push_back(flag("run.video", "write the annotated video of both views (out_dir/run.avi)",
                   FIELD(bool, c.video)));
  k.push_back(flag("run.auto_start", "feeding on at start (false: only after the start command)",
                   FIELD(bool, c.auto_start)));
  // [camera]
  k.push_back(text("camera.left",
                   "left camera (/dev/videoN or N), video file or image folder; empty = the scene",
                   FIELD(std::string, c.left)));
  k.push_back(text("camera.right", "right camera, video file or image folder",
                   FIELD(std::string, c.right)));
  k.push_back(integer("camera.width_px", "px", 160, 4096, "capture width", FIELD(int, c.width_px)));
  k.push_back(
      integer("camera.height_px", "px", 120, 4096, "capture height", FIELD(int, c.height_px)));
  k.push_back(num("camera.fps", "Hz", 1, 120, "capture rate", FIELD(double, c.camera_fps)));
  // [calibration]
  k.push_back(text("calibration.file",
                   "stereo calibration (OpenCV YAML with K / D / R / T, as `mealassist calibrate` "
                   "or OpenCV's stereo_calib write it); empty = the thesis hardware",
                   FIELD(std::string, c.calib_file)));
  k.push_back(text("calibration.extrinsics",
                   "with a calibration made by OpenCV's stereo_calib sample: its extrinsics.yml "
                   "(R, T), calibration.file being its intrinsics.yml (M1, D1, M2, D2); empty = "
                   "both in calibration.file",
                   FIELD(std::string, c.calib_extrinsics)));
  k.push_back(num("calibration.t_unit_mm", "mm", 0, 10000,
                  "with such a calibration: millimetres per unit of its T (the square size it was "
                  "calibrated with, e.g. 25 for 25 mm squares given as 1); required for it",
                  FIELD(double, c.calib_t_unit_mm)));
  k.push_back(choice("calibration.model", "pinhole|angle|angle-uncorrected", "triangulation model",
                     FIELD(std::string, c.model)));
  // [detector]
  k.push_back(
      choice("detector.preset", "default|thesis", "detector preset", FIELD(std::string, c.preset)));
  k.push_back(text("detector.model",
                   "the default preset's face alignment model, a file from `mealassist train`; "
                   "empty = the built-in one",
                   FIELD(std::string, c.detector_model)));
  k.push_back(num("detector.lip_start", "", 0, 1,
                  "the default preset's lip trees start from their mean shape (0) or from the "
                  "68-point trees' lips (1; between, a blend): 1 reads more open mouths open on "
                  "photos, but lags a closing mouth (docs/detector.md)",
                  FIELD(double, c.detector_lip_start)));
  // [perception]
  k.push_back(num("perception.max_epipolar_px", "px", 0.5, 50,
                  "left/right consistency: largest epipolar mismatch of the two mouths",
                  FIELD(double, c.perception.max_epipolar_px)));
  k.push_back(num("perception.max_epipolar_unrefined_px", "px", 0.5, 50,
                  "the same for the detectors' own points, when the patch match fails (e.g. the "
                  "spoon covers the mouth)",
                  FIELD(double, c.perception.max_epipolar_unrefined_px)));
  k.push_back(
      flag("perception.refine_match",
           "refine the mouth's disparity by matching each view's mouth patch in the other view",
           FIELD(bool, c.perception.refine_match)));
  k.push_back(num("perception.min_match_score", "", 0, 1, "correlation (ZNCC) a patch match needs",
                  FIELD(double, c.perception.min_match_score)));
  k.push_back(num("perception.match_sigma_frac", "", 0, 2,
                  "weights of the patch match across the mouth: a Gaussian of this many mouth "
                  "widths (0 = uniform)",
                  FIELD(double, c.perception.match_sigma_frac)));
  k.push_back(flag("perception.anchor_to_nostrils",
                   "follow the mouth through the nostrils (never covered by the spoon), with the "
                   "offset learned while the spoon is clear of the mouth",
                   FIELD(bool, c.perception.anchor_to_nostrils)));
  k.push_back(num("perception.offset_tau_s", "s", 0, 5,
                  "time constant of the learned mouth-to-nostrils offset",
                  FIELD(double, c.perception.offset_tau_s)));
  k.push_back(num("perception.mouth_depth_offset_mm", "mm", -30, 30,
                  "taken off the matched mouth's depth: the lip corners that decide it lie behind "
                  "the lips' centre (calibrate on the person)",
                  FIELD(double, c.perception.mouth_depth_offset_mm)));
  k.push_back(num("perception.min_depth_mm", "mm", 50, 5000, "nearest plausible mouth",
                  FIELD(double, c.perception.min_depth_mm)));
  k.push_back(num("perception.max_depth_mm", "mm", 50, 5000, "farthest plausible mouth",
                  FIELD(double, c.perception.max_depth_mm)));
  k.push_back(num("perception.position_tau_s", "s", 0, 2,
                  "time constant of the 3D mouth filter (0 = off)",
                  FIELD(double, c.perception.position_tau_s)));
  k.push_back(num("perception.opening_tau_s", "s", 0, 2,
                  "time constant of the mouth-opening filter (0 = off)",
                  FIELD(double, c.perception.opening_tau_s)));
  k.push_back(num("perception.jump_reset_mm", "mm", 5, 1000,
                  "a mouth jump larger than this restarts the filter",
                  FIELD(double, c.perception.jump_reset_mm)));
  k.push_back(num("perception.head_down_pitch_deg", "deg", 10, 80,
                  "head down when the 3D eyes-to-mouth line leans back more than this",
                  FIELD(double, c.perception.head_down_pitch_deg)));
  // [arm]
  k.push_back(num("arm.camera_to_base_mm", "mm", 100, 1000,
                  "arm base (joint 1) this far in front of the cameras, along Z",
                  FIELD(double, c.camera_to_base_mm)));
  k.push_back(num("arm.plane_below_cameras_mm", "mm", -300, 300,
                  "the arm's plane lies this far below the cameras' optical centres",
                  FIELD(double, c.plane_below_cameras_mm)));
  k.push_back(num("arm.plane_tolerance_mm", "mm", 0, 50,
                  "largest height of the mouth off the arm's plane that is still fed",
                  FIELD(double, c.arm.plane_tolerance_mm)));
  k.push_back(num("arm.home_x_mm", "mm", -220, 220, "home position of the spoon tip, arm frame x",
                  FIELD(double, c.motion.home_tip_mm.x_mm)));
  k.push_back(num("arm.home_y_mm", "mm", -220, 220, "home position of the spoon tip, arm frame y",
                  FIELD(double, c.motion.home_tip_mm.y_mm)));
  k.push_back(num("arm.speed_derating", "", 0.05, 1,
                  "fraction of the KRS-6003HV's no-load speed (4.76 rad/s) the joints may use",
                  FIELD(double, c.speed_derating)));
  k.push_back(num("arm.rate_hz", "Hz", 10, 200, "servo command rate",
                  FIELD(double, c.motion.limits.rate_hz)));
  k.push_back(num("arm.min_move_s", "s", 0.2, 10, "shortest joint move (the thesis: 0.8 s)",
                  FIELD(double, c.motion.limits.min_duration_s)));
  k.push_back(integer("arm.safe_min_counts", "counts", 3500, 11500,
                      "lowest servo position ever sent", FIELD(int, c.arm.safe_counts.min_counts)));
  k.push_back(integer("arm.safe_max_counts", "counts", 3500, 11500,
                      "highest servo position ever sent",
                      FIELD(int, c.arm.safe_counts.max_counts)));
  // [servo]
  k.push_back(
      text("servo.port",
           "serial device of the USB-ICS adapter or RCB-4 board, or `sim` for the simulated board",
           FIELD(std::string, c.port)));
  k.push_back(
      choice("servo.protocol", "ics|rcb4", "servo protocol", [](RunConfig& c) -> std::string& {
        static thread_local std::string s;
        s = c.bus.protocol == servo::Protocol::kIcs ? "ics" : "rcb4";
        return s;
      }));
  k.push_back(integer("servo.baud", "baud", 9600, 1250000,
                      "line rate (ICS: 115200, 625000 or 1250000)", FIELD(int, c.bus.baud)));
  k.push_back(integer("servo.reply_timeout_ms", "ms", 1, 1000,
                      "time a servo has to answer one command (the simulated board on simulated "
                      "time gets at least 250 ms: the machine's load is no servo fault)",
                      [](RunConfig& c) -> int& {
                        static thread_local int v;
                        v = static_cast<int>(c.bus.reply_timeout.count() / 1000);
                        return v;
                      }));
  k.push_back(integer("servo.retries", "", 0, 10, "extra attempts after a failed command",
                      FIELD(int, c.bus.retries)));
  KeyDef ids{"servo.ids",
             Kind::int_list,
             "",
             0,
             31,
             "",
             "servo IDs of joints 1, 2, 3",
             {},
             {},
             {},
             {},
             FIELD(std::vector<int>, c.bus.ids)};
  k.push_back(ids);
  // [controller]
  auto& C = k;
  C.push_back(integer("controller.confirm_frames", "frames", 1, 30,
                      "frames a mouth state must hold before it counts",
                      FIELD(int, c.controller.confirm_frames)));
  C.push_back(integer("controller.face_lost_frames", "frames", 1, 30,
                      "frames without a face before the spoon retracts",
                      FIELD(int, c.controller.face_lost_frames)));
  C.push_back(integer("controller.head_down_frames", "frames", 1, 30,
                      "frames of head drop before the spoon retracts",
                      FIELD(int, c.controller.head_down_frames)));
  C.push_back(num("controller.stale_frame_s", "s", 0.02, 2,
                  "no new frame for this long: the camera is stale, the spoon retracts",
                  FIELD(double, c.controller.stale_frame_s)));
  C.push_back(num("controller.open_on", "", 0, 1,
                  "fixed threshold: open above this opening (inner-lip gap / mouth width)",
                  FIELD(double, c.controller.open_on)));
  C.push_back(num("controller.open_off", "", 0, 1, "fixed threshold: closed below this opening",
                  FIELD(double, c.controller.open_off)));
  C.push_back(num(
      "controller.baseline_s", "s", 0, 30,
      "learn the person's closed and open mouth over this long after start (0 = fixed thresholds)",
      FIELD(double, c.controller.baseline_s)));
  C.push_back(num("controller.baseline_min_span", "", 0, 1,
                  "the learned open - closed must be at least this to be used",
                  FIELD(double, c.controller.baseline_min_span)));
  C.push_back(num("controller.baseline_on_frac", "", 0, 1,
                  "learned open threshold: closed + this x (open - closed)",
                  FIELD(double, c.controller.baseline_on_frac)));
  C.push_back(num("controller.baseline_off_frac", "", 0, 1,
                  "learned close threshold: closed + this x (open - closed)",
                  FIELD(double, c.controller.baseline_off_frac)));
  C.push_back(num("controller.standoff_mm", "mm", 10, 150,
                  "the spoon pauses this far in front of the mouth",
                  FIELD(double, c.controller.standoff_mm)));
  C.push_back(num("controller.entry_depth_mm", "mm", 0, control::kMaxEntryDepthMm,
                  "the spoon enters this far past the mouth centre",
                  FIELD(double, c.controller.entry_depth_mm)));
  C.push_back(num("controller.pause_s", "s", 0, 10, "pause at the stand-off point before entering",
                  FIELD(double, c.controller.pause_s)));
  C.push_back(num("controller.approach_speed_mm_s", "mm/s", 10, 400,
                  "spoon speed to the stand-off point",
                  FIELD(double, c.controller.approach_speed_mm_s)));
  C.push_back(num("controller.entry_speed_mm_s", "mm/s", 5, 100,
                  "spoon speed into and out of the mouth",
                  FIELD(double, c.controller.entry_speed_mm_s)));
  C.push_back(num("controller.head_move_limit_mm", "mm", 5, 200,
                  "the mouth moving more than this from the aim re-aims or retracts",
                  FIELD(double, c.controller.head_move_limit_mm)));
  C.push_back(num("controller.track_mm", "mm", 0, 50,
                  "while approaching or pausing, the stand-off point follows a mouth drifting more "
                  "than this (0 = off)",
                  FIELD(double, c.controller.track_mm)));
  C.push_back(num("controller.release_speed_mm_s", "mm/s", 5, 400,
                  "spoon speed of the retraction after an emergency-stop release",
                  FIELD(double, c.controller.release_speed_mm_s)));
  return k;
}
#undef FIELD

const std::vector<KeyDef>& keys() {
  static const std::vector<KeyDef> k = make_keys();
  return k;
}

std::string fmt(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::string range_text(const KeyDef& d) {
  switch (d.kind) {
    case Kind::number:
    case Kind::integer:
      return fmt(d.lo) + ".." + fmt(d.hi);
    case Kind::boolean:
      return "true | false";
    case Kind::choice: {
      std::string s = d.choices;
      for (std::size_t p = 0; (p = s.find('|', p)) != std::string::npos; p += 3)
        s.replace(p, 1, " | ");
      return s;
    }
    case Kind::int_list:
      return "list of " + fmt(d.lo) + ".." + fmt(d.hi);
    case Kind::text:
      return "text";
  }
  return "";
}

std::string fmt_exact(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.17g", v);
  std::string s = b;
  // Shortest text that reads back to the same double.
  for (int prec = 1; prec < 17; ++prec) {
    std::snprintf(b, sizeof b, "%.*g", prec, v);
    if (std::strtod(b, nullptr) == v) {
      s = b;
      break;
    }
  }
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

std::string toml_string(const std::string& v) {
  std::string o = "\"";
  for (char ch : v) {
    if (ch == '"' || ch == '\\') o += '\\';
    o += ch;
  }
  return o + "\"";
}

std::string default_of(const KeyDef& d, RunConfig& c, bool exact = false) {
  switch (d.kind) {
    case Kind::number:
      return exact ? fmt_exact(d.num(c)) : fmt(d.num(c));
    case Kind::integer:
      return std::to_string(d.integer(c));
    case Kind::boolean:
      return d.flag(c) ? "true" : "false";
    case Kind::choice:
    case Kind::text:
      return exact ? toml_string(d.text(c)) : "\"" + d.text(c) + "\"";
    case Kind::int_list: {
      std::string s = "[";
      for (std::size_t i = 0; i < d.list(c).size(); ++i)
        s += (i ? ", " : "") + std::to_string(d.list(c)[i]);
      return s + "]";
    }
  }
  return "";
}

[[noreturn]] void bad(const std::string& origin, const KeyDef& d, const std::string& what) {
  throw ConfigError(origin + ": " + d.key + " " + what + " (allowed: " + range_text(d) +
                    (d.unit[0] ? std::string(" ") + d.unit : std::string()) + ")");
}

bool in_choices(const KeyDef& d, const std::string& v) {
  std::stringstream ss(d.choices);
  std::string item;
  while (std::getline(ss, item, '|'))
    if (item == v) return true;
  return false;
}

void apply_special(RunConfig& c, const KeyDef& d, const std::string& v) {
  const std::string key = d.key;
  if (key == "servo.protocol")
    c.bus.protocol = v == "ics" ? servo::Protocol::kIcs : servo::Protocol::kRcb4;
}

void set_key(RunConfig& c, const KeyDef& d, const toml::node& n, const std::string& origin) {
  switch (d.kind) {
    case Kind::number: {
      const auto v = n.value<double>();
      if (!v || !n.is_number()) bad(origin, d, "must be a number");
      if (!(std::isfinite(*v) && *v >= d.lo && *v <= d.hi))
        bad(origin, d, "= " + fmt(*v) + " is out of range");
      d.num(c) = *v;
      return;
    }
    case Kind::integer: {
      const auto v = n.value<std::int64_t>();
      if (!v || !n.is_integer()) bad(origin, d, "must be a whole number");
      if (static_cast<double>(*v) < d.lo || static_cast<double>(*v) > d.hi)
        bad(origin, d, "= " + std::to_string(*v) + " is out of range");
      if (std::string(d.key) == "servo.reply_timeout_ms") {
        c.bus.reply_timeout = std::chrono::microseconds(*v * 1000);
        return;
      }
      d.integer(c) = static_cast<int>(*v);
      return;
    }
    case Kind::boolean: {
      const auto v = n.value<bool>();
      if (!v || !n.is_boolean()) bad(origin, d, "must be true or false");
      d.flag(c) = *v;
      return;
    }
    case Kind::text:
    case Kind::choice: {
      const auto v = n.value<std::string>();
      if (!v || !n.is_string()) bad(origin, d, "must be a quoted text");
      if (v->size() > 4096) bad(origin, d, "is longer than 4096 characters");
      if (d.kind == Kind::choice && !in_choices(d, *v))
        bad(origin, d, "= \"" + *v + "\" is not allowed");
      if (std::string(d.key) == "servo.protocol") {
        apply_special(c, d, *v);
        return;
      }
      d.text(c) = *v;
      return;
    }
    case Kind::int_list: {
      const toml::array* a = n.as_array();
      if (!a || a->empty() || a->size() > 8)
        bad(origin, d, "must be a list of 1 to 8 whole numbers");
      std::vector<int> out;
      for (const toml::node& e : *a) {
        const auto v = e.value<std::int64_t>();
        if (!v || !e.is_integer() || static_cast<double>(*v) < d.lo ||
            static_cast<double>(*v) > d.hi)
          bad(origin, d, "has an item out of range");
        out.push_back(static_cast<int>(*v));
      }
      d.list(c) = out;
      return;
    }
  }
}

void derive(RunConfig& c) {
  c.arm.camera_to_arm = arm::CameraToArm::thesis(c.camera_to_base_mm);
  c.arm.camera_to_arm.translation_mm[2] = c.plane_below_cameras_mm;
  const double v = arm::kKrsNoLoadSpeedRadS * c.speed_derating;
  for (std::size_t j = 0; j < arm::kJointCount; ++j) {
    c.motion.limits.max_velocity_rad_s[j] = v;
    c.motion.limits.max_acceleration_rad_s2[j] = v / 0.2;
  }
  c.bus.safe.min_counts = c.arm.safe_counts.min_counts;
  c.bus.safe.max_counts = c.arm.safe_counts.max_counts;
}

}  // namespace

RunConfig default_run_config() {
  RunConfig c;
  // The thesis arm's reach along its y axis is narrow (tip y 155..220 mm straight ahead with
  // the safe count range): a 25 mm stand-off and 8 mm entry fit a mouth at y 180..210 mm,
  // i.e. Z = 490..520 mm with the base 310 mm in front of the cameras.
  c.controller.standoff_mm = 25.0;
  c.controller.entry_depth_mm = 8.0;
  c.controller.entry_speed_mm_s = 60.0;
  // The default detector's lip gap on a drawn or real face spans less than the fixed 0.12 /
  // 0.20 thresholds assume: a learned span of 0.05 is a usable per-person baseline.
  c.controller.baseline_min_span = 0.05;
  c.bus.reply_timeout = std::chrono::microseconds(50000);
  c.bus.retries = 1;
  derive(c);
  return c;
}

void validate(const RunConfig& c) {
  arm::validate(c.arm);
  arm::validate(c.motion.limits);
  c.bus.validate();
  c.controller.validate();
  c.perception.validate();
  if (!arm::Arm(c.arm).solve_planar(c.motion.home_tip_mm).ok())
    throw ConfigError("arm.home_x_mm / arm.home_y_mm: the home tip (" +
                      fmt(c.motion.home_tip_mm.x_mm) + ", " + fmt(c.motion.home_tip_mm.y_mm) +
                      ") mm cannot be reached inside the joint limits and safe counts");
  if (c.bus.ids.size() != static_cast<std::size_t>(arm::kJointCount))
    throw ConfigError("servo.ids must list exactly 3 IDs (joints 1, 2, 3)");
  if (c.left.empty() != c.right.empty())
    throw ConfigError("camera.left and camera.right must be given together");
  if (c.preset != "default" && c.preset != "thesis")
    throw ConfigError("detector.preset must be default or thesis");
  if (!c.detector_model.empty() && c.preset != "default")
    throw ConfigError("detector.model is the default preset's alignment model; detector.preset '" +
                      c.preset + "' does not use it");
  if (c.detector_lip_start != 0.0 && c.preset != "default")
    throw ConfigError("detector.lip_start is the default preset's; detector.preset '" + c.preset +
                      "' has no lip trees");
  if (!stereo::model_kind_from_string(c.model))
    throw ConfigError("calibration.model must be pinhole, angle or angle-uncorrected");
}

RunConfig parse_run_config(const std::string& text, const std::string& origin) {
  toml::table root;
  try {
    root = toml::parse(text, origin);
  } catch (const toml::parse_error& e) {
    const auto& where = e.source().begin;
    throw ConfigError(origin + ":" + std::to_string(where.line) + ": " +
                      std::string(e.description()));
  }
  RunConfig c = default_run_config();
  for (const auto& [section, node] : root) {
    const toml::table* t = node.as_table();
    if (!t)
      throw ConfigError(origin + ": `" + std::string(section.str()) + "` must be a [section]");
    for (const auto& [name, value] : *t) {
      const std::string key = std::string(section.str()) + "." + std::string(name.str());
      const KeyDef* d = nullptr;
      for (const KeyDef& k : keys())
        if (key == k.key) d = &k;
      if (!d)
        throw ConfigError(origin + ": unknown key " + key +
                          " (docs/configuration.md lists the keys)");
      set_key(c, *d, value, origin);
    }
  }
  derive(c);
  try {
    validate(c);
  } catch (const ConfigError& e) {
    throw ConfigError(origin + ": " + e.what());
  }
  return c;
}

RunConfig load_run_config(const std::string& path) {
  // Only a regular file (a FIFO is refused without blocking), up to 256 kB
  // (MEALASSIST_MAX_FILE_BYTES overrides it, docs/reliability.md).
  if (const std::string p = io::regular_file_problem(path, kMaxConfigBytes); !p.empty())
    throw ConfigError(path + ": not a readable configuration file (" + p + ")");
  try {
    return parse_run_config(io::read_regular_text(path, "configuration file", kMaxConfigBytes),
                            path);
  } catch (const IoError& e) {
    throw ConfigError(e.what());
  }
}

std::vector<ConfigKey> config_keys() {
  std::vector<ConfigKey> out;
  RunConfig c = default_run_config();
  for (const KeyDef& d : keys())
    out.push_back({d.key, d.unit, range_text(d), d.doc, default_of(d, c)});
  return out;
}

std::vector<ConfigKey> config_values(const RunConfig& c) {
  std::vector<ConfigKey> out;
  RunConfig copy = c;
  for (const KeyDef& d : keys())
    out.push_back({d.key, d.unit, range_text(d), d.doc, default_of(d, copy)});
  return out;
}

std::string default_config_toml() {
  std::ostringstream os;
  os << "# mealassist run configuration: every key with its default, unit and allowed range.\n"
        "# Give only the keys you change; `mealassist run --config FILE` validates the file\n"
        "# before anything moves.\n";
  std::string section;
  for (const ConfigKey& k : config_keys()) {
    const std::string s = k.key.substr(0, k.key.find('.'));
    if (s != section) {
      os << "\n[" << s << "]\n";
      section = s;
    }
    os << "# " << k.doc << " (" << (k.unit.empty() ? "" : k.unit + ", ") << k.range << ")\n";
    os << k.key.substr(k.key.find('.') + 1) << " = " << k.default_text << "\n";
  }
  return os.str();
}

std::string config_toml(const RunConfig& c) {
  std::ostringstream os;
  os << "# mealassist run configuration in force for this run (every key; numbers exact).\n";
  std::string section;
  RunConfig copy = c;
  for (const KeyDef& d : keys()) {
    const std::string key = d.key;
    const std::string s = key.substr(0, key.find('.'));
    if (s != section) {
      os << "\n[" << s << "]\n";
      section = s;
    }
    os << key.substr(key.find('.') + 1) << " = " << default_of(d, copy, true) << "\n";
  }
  return os.str();
}

}  // namespace mealassist::app
