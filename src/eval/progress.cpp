#include "mealassist/eval/progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace mealassist::eval {

bool stderr_is_tty() { return ::isatty(STDERR_FILENO) == 1; }

ProgressBar::ProgressBar(std::ostream& os, bool tty) : os_(os), tty_(tty) {}

std::string ProgressBar::render(const std::string& stage, int done, int total, double elapsed,
                                int width) {
  const double frac = total > 0 ? std::clamp(static_cast<double>(done) / total, 0.0, 1.0) : 1.0;
  const int fill = static_cast<int>(std::lround(frac * width));
  std::string bar = stage + " [" + std::string(static_cast<size_t>(fill), '#') +
                    std::string(static_cast<size_t>(width - fill), '.') + "] ";
  char buf[96];
  std::snprintf(buf, sizeof buf, "%d/%d %3.0f%% %.0fs", done, total, frac * 100.0, elapsed);
  bar += buf;
  if (done > 0 && done < total) {
    std::snprintf(buf, sizeof buf, " eta %.0fs", elapsed / done * (total - done));
    bar += buf;
  }
  return bar;
}

void ProgressBar::update(const std::string& stage, int done, int total) {
  const auto now = std::chrono::steady_clock::now();
  if (stage != stage_) {
    if (open_line_) os_ << "\n";
    open_line_ = false;
    stage_ = stage;
    stage_start_ = now;
    done_line_ = false;
    last_print_ = now - std::chrono::hours(1);
  }
  const double elapsed = std::chrono::duration<double>(now - stage_start_).count();
  const double since = std::chrono::duration<double>(now - last_print_).count();
  const bool end = done >= total;
  if (tty_) {
    if (since < 0.1 && !end) return;
    os_ << "\r" << render(stage, done, total, elapsed) << "\x1b[K" << std::flush;
    open_line_ = true;
  } else {
    // Not a terminal (a log file, a pipe): one line per stage, when it ends.
    if (!end || done_line_) return;
    os_ << render(stage, done, total, elapsed) << "\n" << std::flush;
    done_line_ = true;
  }
  last_print_ = now;
}

void ProgressBar::finish() {
  if (open_line_) os_ << "\n" << std::flush;
  open_line_ = false;
}

}  // namespace mealassist::eval
