// What a feeding run records for its summary: bites, tip errors against the truth, reaction
// times, safety events with the moment the truth first showed them, per-stage times.
// Internal to src/app.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "mealassist/arm/frames.hpp"
#include "mealassist/control/controller.hpp"
#include "mealassist/io/scene.hpp"

namespace mealassist::app {

/// Per-stage wall times of one processed frame pair, ms.
struct StageTimes {
  double detect_left_ms = 0, detect_right_ms = 0, observe_ms = 0, control_ms = 0, total_ms = 0;
};

/// Times of onsets in the scene's truth (for "the frame that shows it").
struct TruthWatch {
  bool have = false;
  bool face_visible = true, mouth_open = false, head_down = false, corrupt = false;
  double face_lost_at = -1, open_at = -1, closed_at = -1, head_down_at = -1, corrupt_at = -1;
  io::SceneTruth last;
};

struct BiteRecord {
  int number = 0;
  double open_truth_s = -1;       ///< the true mouth opening before the approach
  double approach_cmd_s = -1;     ///< first servo command of the approach
  double close_truth_s = -1;      ///< the true mouth closing while the spoon was in
  double withdraw_cmd_s = -1;     ///< first servo command of the withdrawal
  bool close_pending = false;     ///< the arm responded before the true mouth crossed "closed"
  double standoff_error_mm = -1;  ///< tip vs true mouth - stand-off, in the arm's plane
  double standoff_height_mm = 0;  ///< the true mouth's height off the arm's plane there
  double standoff_dx_mm = 0, standoff_dy_mm = 0;  ///< tip minus where it should be, arm frame
  double entry_error_mm = -1;  ///< tip at the deepest point vs true mouth + entry depth
  double deepest_y_mm = -std::numeric_limits<double>::infinity();
  double deepest_expected_y_mm = 0, deepest_x_err_mm = 0;
  bool done = false;
};

struct SafetyRecord {
  double t_s = 0;
  std::int64_t frame = -1;
  control::Trigger trigger = control::Trigger::none;
  control::State from = control::State::home, to = control::State::home;
  control::Outcome outcome = control::Outcome::none;
  double shown_s = -1;     ///< when the truth (or, without truth, perception) first showed it
  double response_s = -1;  ///< first servo command of the outcome (hold: the last one sent)
  bool response_pending = false;
  double last_t_s = 0;  ///< the last step that repeated it (refusals repeat every frame)
  int repeats = 0;
};

/// Times of a whole run in fixed memory: 10 us buckets up to 100 ms (beyond: the last one),
/// percentiles to 10 us, the maximum exact.
class TimeHistogram {
 public:
  void add(double ms) {
    const double b = std::floor(std::max(0.0, ms) * 100.0);
    ++counts_[static_cast<std::size_t>(std::min(b, static_cast<double>(kBuckets - 1)))];
    ++n_;
    max_ = std::max(max_, ms);
  }
  double percentile(double p) const {
    if (n_ == 0) return 0.0;
    const auto want = static_cast<std::uint64_t>(std::ceil(p * static_cast<double>(n_)));
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < kBuckets; ++i) {
      seen += counts_[i];
      if (seen >= std::max<std::uint64_t>(want, 1)) return (static_cast<double>(i) + 0.5) / 100.0;
    }
    return max_;
  }
  double max() const { return max_; }

 private:
  static constexpr std::size_t kBuckets = 10000;
  std::array<std::uint32_t, kBuckets> counts_{};
  std::uint64_t n_ = 0;
  double max_ = 0.0;
};

}  // namespace mealassist::app
