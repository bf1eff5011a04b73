// The caregiver's dashboard: `mealassist run --ui` serves a page (web/, built into the
// program) and a small JSON API from an HTTP server on its own threads. It is an
// app::RunView: the loop hands it each processed pair (copied into a free slot of three,
// never waited on, older frames dropped) and polls it for commands and settings every servo
// tick. JPEGs are drawn and encoded on the server's threads, at most once per view per
// min_encode_interval_s whatever the number of browsers.
//
// API (docs/dashboard.md): GET / and /assets/NAME (the page), GET /api/state[?since=SEQ],
// GET /api/frame/left.jpg | right.jpg, POST /api/command {"command": NAME}, POST /api/settings
// {"approach_speed_mm_s": .., "entry_speed_mm_s": .., "standoff_mm": .., "pause_s": ..}.
// The POSTs need "Authorization: Bearer TOKEN" (401 otherwise); everything else is 404.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "mealassist/app/run_config.hpp"
#include "mealassist/app/run_view.hpp"
#include "mealassist/web/access.hpp"

namespace mealassist::web {

struct DashboardOptions {
  ListenAddress listen;
  std::string token;  ///< control token; empty: random_token()
  app::RunConfig
      config;        ///< the run's configuration: shown read-only, and where the spoon is drawn
  int threads = 12;  ///< HTTP worker threads (a browser keeps a few connections open)
  double min_encode_interval_s = 0.08;  ///< a view's JPEG is re-encoded at most this often
  int jpeg_quality = 80;
  double command_wait_s = 1.0;  ///< a POST answers once the loop took the command, or after this
};

/// The API's command names: start, pause, bite_now, go_home, estop, release.
std::optional<control::Command> command_from_string(std::string_view name);

class Dashboard final : public app::RunView {
 public:
  /// Binds the address and starts serving. Throws DeviceError when it cannot be bound,
  /// ConfigError when the configuration's calibration cannot be read.
  explicit Dashboard(DashboardOptions options);
  ~Dashboard() override;  ///< stops the server (open requests are answered first)
  Dashboard(const Dashboard&) = delete;
  Dashboard& operator=(const Dashboard&) = delete;

  int port() const;
  const std::string& token() const;
  /// http://HOST:PORT/ (the page; add ?token=... to unlock the controls once).
  std::string url() const;

  // app::RunView (called by the loop's thread; none of them waits on the server)
  void on_frame(const app::RunSnapshot& snapshot) override;
  std::optional<control::Command> take_command() override;
  std::optional<app::SettingsChange> take_settings() override;
  void settings_result(bool applied, const std::string& message) override;
  void on_end() override;

  /// Frames handed over by the loop / taken by the server (the rest were dropped).
  long frames_received() const;
  long frames_taken() const;

  /// Post a command as the API does (for tests and a local keyboard): queued for the next
  /// tick, an emergency stop ahead of everything queued.
  void post_command(control::Command c);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mealassist::web
