// A recording of a run: both camera streams losslessly (one PNG per view per pair), each
// pair's timestamp and the synthetic scene's truth in an index, beside the files the run
// writes itself (the configuration, the calibration, the event log). docs/recording.md gives
// the folder's format.
//
//   DIR/recording.json   manifest: format, source, image size, frame period, counts (rewritten
//                        when the recording is closed, "complete": true)
//   DIR/frames.csv       one line per pair, appended once both PNGs are complete
//   DIR/frames/NNNNNN_L.png, NNNNNN_R.png   the pair with source frame number NNNNNN
//
// RecordingWriter encodes and writes on its own threads (2, at nice 10, below the loop) from a
// fixed set of slots: push() copies
// a pair into a free slot and returns at once; with no free slot the pair is dropped and
// counted (or, for a run on simulated time that is not paced, push() waits for a slot: there
// is no wall-clock deadline to miss). A write error (full disk, file-size limit, permissions)
// is counted and kept, the pair is not indexed, and writing goes on with the next pair.
//
// RecordingSource replays a recording as a StereoSource on its recorded timestamps. A
// recording cut off while being written (a missing or partial last PNG, a partial last index
// line, no closing manifest) replays up to its last complete pair and says where it stopped
// (end_note()); a folder that is no recording is an IoError naming what is missing.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "mealassist/io/stereo_source.hpp"

namespace mealassist::io {

inline constexpr const char* kRecordingFormat = "mealassist-recording";
inline constexpr int kRecordingVersion = 1;

/// What the manifest says about the recorded source.
struct RecordingInfo {
  std::string dir;
  std::string source;  ///< the recorded source's describe()
  bool live = false;   ///< recorded from wall-clock devices (cameras)
  int width_px = 0, height_px = 0;
  double period_s = 1.0 / 30.0;
  bool complete = false;   ///< closed normally (false: cut off while being written)
  int pairs_written = -1;  ///< from a closed manifest; -1 when unknown
  int pairs_dropped = -1;  ///< pairs the writer had no slot for (closed manifest)
  int write_errors = -1;
};

/// Writer settings.
struct RecordingWriterOptions {
  std::string dir;
  int slots = 8;  ///< pairs waiting to be written at most (2..256)
  bool wait_when_full =
      false;  ///< simulated, unpaced time only: wait for a slot instead of dropping
  int png_compression =
      1;            ///< zlib level 0..9 (1 with Huffman-only coding: the fastest that compresses)
  int threads = 2;  ///< writer threads (1..4), each encoding whole pairs
  std::string source;  ///< the source's describe()
  bool live = false;
  cv::Size size;
  double period_s = 1.0 / 30.0;
};

/// Counts of a writer so far.
struct RecordingStatus {
  int pushed = 0;        ///< pairs handed to push()
  int written = 0;       ///< pairs written and indexed
  int dropped = 0;       ///< no free slot: not written
  int write_errors = 0;  ///< pairs lost to a write error
  std::string first_error;
  std::int64_t bytes = 0;  ///< PNG bytes written
};

class RecordingWriter {
 public:
  /// Creates DIR and DIR/frames and writes the manifest (not complete yet) and the index's
  /// header. Throws IoError naming the path when that fails (nothing is running then).
  explicit RecordingWriter(RecordingWriterOptions options);
  /// Closes (finish()) when not closed yet.
  ~RecordingWriter();
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  /// Copies the pair into a free slot; false when it was dropped (no free slot).
  bool push(const StereoFrame& frame);
  /// A write error not yet taken (the first of each burst: one message per second at most).
  bool take_error(std::string& message);
  RecordingStatus status() const;
  /// Writes what is queued, stops the thread, rewrites the manifest as complete with the
  /// counts. Returns the final counts. Never throws (a failure is in the counts).
  RecordingStatus finish();
  const std::string& dir() const { return options_.dir; }

 private:
  struct Slot {
    cv::Mat left, right;
    double t_s = 0;
    std::int64_t index = 0;
    bool corrupt = false, has_truth = false;
    SceneTruth truth;
  };
  void loop();
  bool write_slot(const Slot& s, std::string& why);
  void note_error(const std::string& why);
  void write_manifest(bool complete, const RecordingStatus& st);

  RecordingWriterOptions options_;
  std::vector<Slot> slots_;
  std::vector<std::size_t> free_;  // slot numbers free to fill
  std::deque<std::size_t> queue_;  // slot numbers filled, oldest first
  mutable std::mutex mutex_;
  std::condition_variable cv_, cv_free_;
  bool done_ = false, finished_ = false;
  RecordingStatus status_;
  std::string pending_error_;
  double last_error_report_s_ = -1e9;
  std::mutex index_mutex_;
  std::FILE* index_ = nullptr;
  std::vector<std::thread> threads_;
};

/// Reads a recording's manifest. Throws IoError naming the folder and what is wrong.
RecordingInfo read_recording_info(const std::string& dir);

/// A recording as a source (simulated clock: live() is false; the recorded timestamps).
class RecordingSource final : public StereoSource {
 public:
  /// Throws IoError when DIR is no readable recording (no manifest, a manifest of another
  /// format, no index, no complete pair).
  explicit RecordingSource(const std::string& dir);
  std::string describe() const override;
  cv::Size size() const override { return {info_.width_px, info_.height_px}; }
  double period_s() const override { return info_.period_s; }
  bool live() const override { return false; }
  bool next(StereoFrame& out) override;

  const RecordingInfo& info() const { return info_; }
  /// Pairs in the index (complete lines).
  std::size_t pairs() const { return entries_.size(); }
  /// Why the replay ended before the recording's end ("" when it reached it): the index or a
  /// PNG cut off, the manifest never closed, with the last pair replayed and its time.
  const std::string& end_note() const { return end_note_; }
  /// Path of a recorded view ('L' or 'R') of source frame `index` ("" when not recorded).
  std::string frame_path(std::int64_t index, char view) const;

 private:
  struct Entry {
    std::int64_t index = 0;
    double t_s = 0;
    bool corrupt = false, has_truth = false;
    SceneTruth truth;
  };
  void stop(const std::string& why);
  RecordingInfo info_;
  std::vector<Entry> entries_;
  std::size_t next_ = 0;
  std::string index_note_;  // the index ended inside a line / on a bad line
  std::string end_note_;
  std::int64_t last_index_ = -1;
  double last_t_ = 0;
  std::size_t returned_ = 0;
};

/// One index line (no newline) and its parse; false for a line that is not a complete entry.
/// Lines are appended as the writer threads finish, so they may come out of frame order by a
/// few pairs; the reader sorts them.
std::string recording_index_line(std::int64_t index, double t_s, bool corrupt, bool has_truth,
                                 const SceneTruth& truth);
bool parse_recording_index_line(const std::string& line, std::int64_t& index, double& t_s,
                                bool& corrupt, bool& has_truth, SceneTruth& truth);

}  // namespace mealassist::io
