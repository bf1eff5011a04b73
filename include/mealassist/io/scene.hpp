// The synthetic stereo scene: a product, not a test fake. A head (a 3D surface carrying the
// drawn face of synthetic_face.hpp) at a scripted 3D pose in front of a calibrated camera pair
// is rendered into both views with the lens distortion of the calibration, sensor noise,
// lighting changes and a background; the spoon and the arm's links, where the simulated arm
// holds them, are drawn into both views too. Every frame carries its ground truth. The
// detector runs on the rendered images unchanged: nothing of the truth reaches perception.
//
// Frames: every 3D point is in the stereo rig frame (stereo/types.hpp: origin midway between
// the cameras, +X toward the left camera, +Y up, +Z forward toward the person), mm.
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "mealassist/stereo/calibration.hpp"
#include "mealassist/stereo/types.hpp"

namespace mealassist::io {

/// The head's pose and face at one moment. The head's position is its MOUTH CENTRE (the
/// point the spoon goes to) in the rig frame; yaw turns the face toward +X (the person turns
/// to their right... see docs/scene.md), pitch > 0 drops the chin (head down), roll tilts.
struct HeadPose {
  double mouth_x_mm = 0.0;
  double mouth_y_mm = 0.0;
  double mouth_z_mm = 500.0;
  double yaw_deg = 0.0;
  double pitch_deg = 0.0;
  double roll_deg = 0.0;
  double mouth_open = 0.0;  ///< 0 closed .. 1 wide open (SyntheticFaceParams::mouth_open)
  double brightness = 1.0;  ///< lighting gain on the head (0.3 .. 1.6)
  bool present = true;      ///< false: the person has left the view (no head drawn)
};

/// One keyframe of a script: the pose from time t_s on; between keyframes every number is
/// interpolated linearly, `present` switches at the keyframe.
struct HeadKeyframe {
  double t_s = 0.0;
  HeadPose pose;
};

/// Something that happens to the system at a moment of the script (beyond the head).
enum class SceneEventKind : std::uint8_t {
  camera_stall,   ///< both cameras deliver nothing for duration_s
  frame_drop,     ///< `count` frame pairs are lost
  frame_corrupt,  ///< `count` frame pairs arrive as noise
  servo_silence,  ///< the servo board stops answering for `count` replies (-1: until cleared)
  servo_garbage,  ///< `count` replies are garbage bytes
  estop,          ///< the emergency stop is pressed
  release,        ///< the emergency stop is released
};
std::string_view to_string(SceneEventKind k);

struct SceneEvent {
  double t_s = 0.0;
  SceneEventKind kind = SceneEventKind::camera_stall;
  double duration_s = 0.0;  ///< camera_stall
  int count = 1;            ///< frame_drop, frame_corrupt, servo_silence, servo_garbage
};

/// A scene script: what the head does and what else happens, over duration_s.
/// The text format (one item per line, '#' comments) is documented in docs/scene.md:
///   name    normal meal
///   duration 45
///   at 0   x 0 y 0 z 500 yaw 0 pitch 0 roll 0 open 0 light 1
///   at 5.0 open 0.9          (only the fields given change; the rest carry over)
///   at 9.0 leave             (present = false)   /   at 10 enter (present = true)
///   event 12.5 camera_stall 0.4
///   event 20 servo_silence 3
///   expect bites 3           (what the script's run must show; read by tests and `run`)
///   expect outcome face_lost retract
struct SceneScript {
  std::string name;
  double duration_s = 0.0;
  std::vector<HeadKeyframe> keys;  ///< sorted by t_s, the first at t = 0
  std::vector<SceneEvent> events;  ///< sorted by t_s
  /// "expect" lines, kept as text pairs (key, rest of the line) for tests and summaries.
  std::vector<std::pair<std::string, std::string>> expect;

  /// The pose at time t (clamped to the script).
  HeadPose pose_at(double t_s) const;
};

/// Parses the text format; throws ConfigError naming `origin` and the line number for
/// anything it does not understand (unknown word, bad number, time going backwards,
/// values out of range: |x|, |y| <= 500 mm, 200 <= z <= 1500 mm, angles within +-80 deg,
/// open 0..1, light 0.3..1.6, duration 0 < d <= 36000 s).
SceneScript parse_scene_script(const std::string& text, const std::string& origin);
/// Reads and parses a script file (IoError when unreadable; regular files up to 1 MB).
SceneScript read_scene_script(const std::string& path);
/// The scripts built into the program by name ("meal", "face_lost", ...) and their names.
SceneScript builtin_scene_script(const std::string& name);
std::vector<std::string> builtin_scene_script_names();
/// A long random scene for soak runs (src/io/scene_random.cpp), also built in by the name
/// "soak:SECONDS:SEED" (or "soak:SECONDS", seed 1): a person eating bite after bite (mouth
/// open about 4.5 s, closed about 4.5 s) with small natural head motion, the face leaving and
/// the head dropping now and then, and at random moments camera stalls, dropped and corrupt
/// frames, and single servo replies lost or garbled (the bus's default single retry absorbs
/// them). The last 10 % (at least 40 s; none under 80 s) is the stopping phase: a servo
/// outage of 2 or 3 replies (one failed command) during an approach, then e-stops, each
/// followed by a release (after a release the arm parks with feeding off, so no bites
/// follow). The same length and seed give the same script everywhere. ConfigError for a
/// length outside 10..36000 s or a bad name.
SceneScript soak_scene_script(double duration_s, std::uint32_t seed);
SceneScript soak_scene_script(const std::string& name);

/// The spoon and the arm's links where the simulated arm holds them, rig frame, mm:
/// points[0] the base joint, then elbow, wrist, and the spoon tip (points.size() == 4).
/// The spoon is parallel to the last link; it is drawn with its bowl at the tip.
struct SpoonPose {
  bool present = false;
  std::vector<CameraPointMm> points;
};

/// How the scene is rendered (besides the script).
struct SceneConfig {
  stereo::StereoCalibration calib = stereo::thesis_hardware();  ///< both views' cameras
  double noise_sigma = 2.0;      ///< sensor noise, grey levels (0 = none)
  std::uint32_t seed = 1;        ///< noise
  double face_width_mm = 150.0;  ///< width of the head (its height is 1.3x)
  bool background = true;        ///< a textured wall behind the head (else flat)
};

/// What is true at one frame (for summaries and tests, never for perception).
struct SceneTruth {
  double t_s = 0.0;
  HeadPose pose;                      ///< the script's pose at t_s
  bool face_visible = false;          ///< present and the mouth is inside both images
  CameraPointMm mouth_rig_mm;         ///< 3D mouth centre (on the lips)
  double opening_ratio = 0.0;         ///< inner-lip gap / mouth width of the drawn mouth
  bool mouth_open = false;            ///< mouth_open >= kSyntheticMouthOpenFrom
  stereo::StereoProjection mouth_px;  ///< where the mouth centre appears in both views
};

/// The renderer. Not thread-safe (scratch buffers); cheap to construct.
class SyntheticScene {
 public:
  /// Throws ConfigError for an unusable calibration or config.
  SyntheticScene(SceneScript script, SceneConfig config);

  const SceneScript& script() const;
  const SceneConfig& config() const;
  cv::Size image_size() const;

  /// Ground truth at time t.
  SceneTruth truth_at(double t_s) const;
  /// Renders both views at time t into left / right (reallocated only when their size or
  /// type is wrong): BGR 8-bit, the calibration's image size.
  SceneTruth render(double t_s, const SpoonPose& spoon, cv::Mat& left, cv::Mat& right);

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace mealassist::io
