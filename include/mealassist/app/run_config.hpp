// The configuration of `mealassist run`: one TOML file for cameras, calibration, detector,
// perception, arm, servo, controller and safety. Every key is in one table (config_keys())
// with its unit, range and meaning; the file is validated on load and a bad value is named
// with its key and allowed range before anything moves. docs/configuration.md lists the keys.
#pragma once

#include <string>
#include <vector>

#include "mealassist/arm/arm.hpp"
#include "mealassist/arm/trajectory.hpp"
#include "mealassist/control/controller.hpp"
#include "mealassist/control/motion.hpp"
#include "mealassist/control/observer.hpp"
#include "mealassist/servo/servo_bus.hpp"

namespace mealassist::app {

struct RunConfig {
  // [run]
  std::string scene = "meal";  ///< built-in script name or a .scene file
  bool realtime =
      true;           ///< pace the scene / files at their frame rate (false: as fast as possible)
  double fps = 30.0;  ///< frame rate of the scene and of image folders
  std::string out_dir = "out/run";
  bool video = true;       ///< write the annotated video of both views
  bool auto_start = true;  ///< feeding on at start (else wait for the start command)
  // [camera]
  std::string left;  ///< camera device, video file or image folder (empty: the scene)
  std::string right;
  int width_px = 640;
  int height_px = 480;
  double camera_fps = 30.0;
  // [calibration]
  std::string calib_file;         ///< OpenCV YAML (K / D / R / T); empty = the thesis hardware
  std::string model = "pinhole";  ///< pinhole | angle | angle-uncorrected
  std::string calib_extrinsics;   ///< OpenCV stereo_calib's extrinsics.yml (with its intrinsics.yml
                                  ///< as calib_file)
  double calib_t_unit_mm = 0.0;   ///< mm per unit of that file's T (0: not stated)
  // [detector]
  std::string preset = "default";
  std::string detector_model;       ///< alignment model file (`mealassist train`); empty = built in
  double detector_lip_start = 0.0;  ///< vision::DetectorConfig::align_lip_start
  // [perception]
  control::ObserverConfig perception;
  // [arm]
  double camera_to_base_mm = 310.0;      ///< arm base this far in front of the cameras along Z
  double plane_below_cameras_mm = 80.0;  ///< the arm's plane lies this far below the cameras
  arm::ArmConfig arm;
  control::MotionConfig motion;
  double speed_derating = 0.5;  ///< fraction of the servo's no-load speed used
  // [servo]
  std::string port = "sim";  ///< serial device, or "sim" for the simulated board
  servo::BusConfig bus;
  // [controller]
  control::ControllerConfig controller;
};

/// The defaults above, with the derived parts (transform, joint speeds) filled in.
RunConfig default_run_config();

/// Reads a TOML file over the defaults. Throws ConfigError naming the file, the key and the
/// allowed range (unknown keys and sections are errors too); regular files up to 256 kB.
RunConfig load_run_config(const std::string& path);
/// Parses TOML text over the defaults (`origin` names it in messages).
RunConfig parse_run_config(const std::string& text, const std::string& origin);
/// Checks the whole configuration (every part's validate(), cross-checks). ConfigError.
void validate(const RunConfig& c);

/// One key of the file.
struct ConfigKey {
  std::string key;    ///< "controller.pause_s"
  std::string unit;   ///< "s", "mm", "" ...
  std::string range;  ///< "0..10", "pinhole | angle | angle-uncorrected"
  std::string doc;
  std::string default_text;
};
std::vector<ConfigKey> config_keys();
/// The same keys with the values of `c` in default_text (the active configuration, e.g. for
/// the dashboard's read-only view).
std::vector<ConfigKey> config_values(const RunConfig& c);
/// The defaults as a commented TOML file (every key with unit, range and meaning).
std::string default_config_toml();
/// The configuration `c` as a TOML file that parse_run_config() reads back to the same values
/// (numbers to full precision): what a recording keeps of its run.
std::string config_toml(const RunConfig& c);

}  // namespace mealassist::app
