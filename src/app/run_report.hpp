// The HTML report of a run or a replay: one self-contained file (inline SVG plots, thumbnails
// as data: URIs, no scripts, nothing fetched). report_html() is pure: the loop collects a
// ReportData as it runs (bounded memory), the edge writes the text. Internal to src/app.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace mealassist::app {

/// One processed pair, as the plots show it.
struct ReportSample {
  double t_s = 0;
  bool mouth_valid = false;
  float x_mm = 0, y_mm = 0, z_mm = 0;  ///< filtered 3D mouth, rig frame
  float opening = -1;                  ///< filtered opening (-1: none)
  bool has_truth = false;
  float truth_opening = 0, truth_z_mm = 0;
  std::uint8_t state = 0;  ///< control::State
};

/// A thumbnail of one pair (both views side by side, small), JPEG bytes in base64.
struct ReportThumb {
  std::int64_t frame = 0;
  double t_s = 0;
  std::string jpeg_base64;
};

struct ReportSafety {
  double t_s = 0;
  std::int64_t frame = -1;
  std::string trigger, from, to, outcome;
  double reaction_ms = -1;
  int repeats = 0;
  std::vector<ReportThumb> thumbs;  ///< the pairs around it, in time order
  int thumbs_after_wanted = 0;      ///< pairs still to add after it (while collecting)
};

struct ReportData {
  std::string title;  ///< "run: scene meal", "replay: recording ..."
  std::string source;
  std::string generated_utc;
  double duration_s = 0;
  int bites = 0;
  std::string final_state;
  int frames_processed = 0, frames_dropped = 0;
  std::vector<std::string> notes;                       ///< e.g. where a cut-off recording stopped
  std::vector<ReportSample> samples;                    ///< decimated to at most kMaxSamples
  int sample_stride = 1;                                ///< every n-th pair kept
  std::vector<std::pair<double, std::uint8_t>> states;  ///< (t_s, state) at each change
  static constexpr int kLatencyBuckets = 500;  ///< 0.1 ms each (0..50 ms), the last one open
  std::array<std::uint32_t, kLatencyBuckets> latency_counts{};
  double latency_p50_ms = 0, latency_p90_ms = 0, latency_p99_ms = 0, latency_max_ms = 0;
  std::vector<ReportSafety> safety;
  std::vector<std::string> state_names;  ///< names of the control::State values

  static constexpr std::size_t kMaxSamples = 20000;
  /// Adds a sample, halving the kept ones (every other) when full.
  void add_sample(const ReportSample& s, std::int64_t count);
  void add_latency(double ms);
};

/// The report as one HTML document.
std::string report_html(const ReportData& data);

/// Base64 of bytes (for data: URIs).
std::string base64(const unsigned char* bytes, std::size_t n);

}  // namespace mealassist::app
