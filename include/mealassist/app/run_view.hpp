// What the feeding loop shows to a viewer (the dashboard, a recorder) and takes from it, behind
// one small interface so the loop never waits on it: on_frame() hands over a snapshot that the
// viewer copies (or drops) and returns at once; take_command() is polled once per tick.
#pragma once

#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "mealassist/arm/kinematics.hpp"
#include "mealassist/arm/servo_map.hpp"
#include "mealassist/control/controller.hpp"
#include "mealassist/control/observer.hpp"

namespace mealassist::app {

/// One processed frame pair and the loop's state after it. The images are the loop's own
/// buffers: valid only during on_frame() (clone what you keep).
struct RunSnapshot {
  double t_s = 0.0;
  std::int64_t frame = 0;
  cv::Mat left, right;  ///< BGR, as captured (never annotated)
  std::array<bool, 2> shape_found{};
  std::array<std::array<vision::PointF, 68>, 2> shape{};  ///< the 68 points of each view
  control::PairObservation observation;                   ///< verdict, filtered 3D mouth, opening
  control::State state = control::State::home;
  int bites = 0;
  arm::JointAngles commanded;  ///< the arm's last commanded pose
  arm::ServoCounts counts;     ///< and its servo counts
  bool sim_board = false;
  double fps = 0.0;         ///< processed pairs per second of run time
  int dropped = 0;          ///< pairs dropped while busy
  double latency_ms = 0.0;  ///< this pair: both detections to the controller's answer
  std::vector<std::string>
      new_events;  ///< controller events since the last snapshot, one line each
};

/// A person's settings a caregiver may change while running (validated by the loop; a bad
/// value is refused with a message, nothing changes).
struct SettingsChange {
  std::optional<double> approach_speed_mm_s, entry_speed_mm_s, standoff_mm, pause_s;
};

class RunView {
 public:
  virtual ~RunView() = default;
  /// Called by the loop after each processed pair. Must not block.
  virtual void on_frame(const RunSnapshot& snapshot) = 0;
  /// Polled by the loop every servo tick: a command from the viewer, if any.
  virtual std::optional<control::Command> take_command() = 0;
  /// Polled by the loop every servo tick: a settings change, if any; the loop reports the
  /// outcome with settings_result().
  virtual std::optional<SettingsChange> take_settings() { return std::nullopt; }
  virtual void settings_result(bool /*applied*/, const std::string& /*message*/) {}
  /// Called once when the run ends.
  virtual void on_end() {}
};

}  // namespace mealassist::app
