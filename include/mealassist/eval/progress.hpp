// Progress on the terminal: a redrawn bar when the stream is a terminal, otherwise one plain
// line per stage (dataset folder) at its end, so logs stay short.
#pragma once

#include <chrono>
#include <ostream>
#include <string>

namespace mealassist::eval {

class ProgressBar {
 public:
  /// tty: draw a bar with '\r'; false: one plain line per stage, at its end.
  ProgressBar(std::ostream& os, bool tty);
  /// Reports `done` of `total` items of `stage` (a new stage starts a new line).
  void update(const std::string& stage, int done, int total);
  /// Ends the current line (call once at the end).
  void finish();
  /// The bar text for a state, without control characters (for tests and logs).
  static std::string render(const std::string& stage, int done, int total, double elapsed_s,
                            int width = 30);

 private:
  std::ostream& os_;
  bool tty_;
  std::string stage_;
  std::chrono::steady_clock::time_point stage_start_, last_print_;
  bool open_line_ = false;
  bool done_line_ = false;  ///< not a terminal: the current stage's line is printed
};

/// True when file descriptor 2 (stderr) is a terminal.
bool stderr_is_tty();

}  // namespace mealassist::eval
