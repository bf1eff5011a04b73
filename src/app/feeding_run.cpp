// The feeding loop (see feeding_run.hpp). Long by nature: FeedingRun's members each do one
// step of the loop; run_feeding() wires them.
#include "mealassist/app/feeding_run.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>

#include "mealassist/common/error.hpp"
#include "mealassist/control/motion.hpp"
#include "mealassist/control/observer.hpp"
#include "mealassist/io/align_model_file.hpp"
#include "mealassist/io/calib_file.hpp"
#include "mealassist/io/image_file.hpp"
#include "mealassist/io/recording.hpp"
#include "mealassist/io/stereo_source.hpp"
#include "mealassist/servo/serial_port.hpp"
#include "mealassist/servo/sim_board.hpp"
#include "mealassist/stereo/model.hpp"
#include "mealassist/vision/detector.hpp"
#include "run_record.hpp"
#include "run_report.hpp"

namespace mealassist::app {

namespace fs = std::filesystem;
using control::State;
using control::Trigger;
using nlohmann::json;

namespace {

// Private_Dirty and Rss of this process (kB) from /proc/self/smaps_rollup; -1 when unreadable.
std::pair<long, long> memory_kb() {
  std::ifstream in("/proc/self/smaps_rollup");
  long priv = -1, rss = -1;
  std::string line;
  while (std::getline(in, line)) {
    long* field = line.rfind("Rss:", 0) == 0             ? &rss
                  : line.rfind("Private_Dirty:", 0) == 0 ? &priv
                                                         : nullptr;
    if (field) *field = std::strtol(line.c_str() + line.find(':') + 1, nullptr, 10);
  }
  return {priv, rss};
}

double wall_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

// ---- the annotated video, written by its own thread (frames dropped, never queued long) ----
class VideoSink {
 public:
  VideoSink(const std::string& path, cv::Size pair_size, double fps) : path_(path) {
    const cv::Size size(pair_size.width * 2, pair_size.height);
    if (!writer_.open(path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, size))
      throw IoError(path + ": the video cannot be written (MJPG / AVI)");
    thread_ = std::thread([this] { loop(); });
  }
  ~VideoSink() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  void push(cv::Mat frame) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (queue_.size() >= 3) {
      ++dropped_;
      return;
    }
    queue_.push_back(std::move(frame));
    cv_.notify_one();
  }
  int written() const { return written_; }
  int dropped() const { return dropped_; }
  const std::string& path() const { return path_; }

 private:
  void loop() {
    for (;;) {
      cv::Mat f;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait(lock, [this] { return done_ || !queue_.empty(); });
        if (queue_.empty()) return;
        f = std::move(queue_.front());
        queue_.pop_front();
      }
      writer_.write(f);
      ++written_;
    }
  }
  std::string path_;
  cv::VideoWriter writer_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<cv::Mat> queue_;
  bool done_ = false;
  std::atomic<int> written_{0}, dropped_{0};
  std::thread thread_;
};

// ---- cameras: a capture thread hands over the newest pair ----
class LiveFeed {
 public:
  explicit LiveFeed(io::StereoSource& src) : src_(src) {
    thread_ = std::thread([this] { loop(); });
  }
  ~LiveFeed() {
    running_ = false;
    thread_.join();
  }
  /// Waits until `deadline_wall_s` for a pair; true when one was taken.
  bool take(io::StereoFrame& out, double deadline_wall_s) {
    std::unique_lock<std::mutex> lock(mutex_);
    const auto dl = std::chrono::steady_clock::time_point(
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double>(deadline_wall_s)));
    cv_.wait_until(lock, dl, [this] { return full_ || !error_.empty(); });
    if (!error_.empty()) throw DeviceError(error_);
    if (!full_) return false;
    std::swap(out, slot_);
    full_ = false;
    busy_ = true;
    return true;
  }
  void done_processing() {
    std::lock_guard<std::mutex> lock(mutex_);
    busy_ = false;
  }
  int dropped() const { return dropped_; }

 private:
  void loop() {
    io::StereoFrame f;
    while (running_) {
      try {
        if (!src_.next(f)) break;
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(mutex_);
        error_ = e.what();
        cv_.notify_all();
        return;
      }
      std::lock_guard<std::mutex> lock(mutex_);
      if (busy_ || full_) {  // the loop is still on the previous pair: drop this one
        ++dropped_;
        continue;
      }
      std::swap(slot_, f);
      full_ = true;
      cv_.notify_all();
    }
  }
  io::StereoSource& src_;
  std::mutex mutex_;
  std::condition_variable cv_;
  io::StereoFrame slot_;
  bool full_ = false, busy_ = false;
  std::string error_;
  std::atomic<int> dropped_{0};
  std::atomic<bool> running_{true};
  std::thread thread_;
};

// The synthetic scene, rendered through `calib` (its images have the calibration's size).
std::unique_ptr<io::StereoSource> make_scene_source(const RunConfig& c,
                                                    const stereo::StereoCalibration& calib) {
  std::error_code ec;
  io::SceneScript script = fs::is_regular_file(c.scene, ec) ? io::read_scene_script(c.scene)
                                                            : io::builtin_scene_script(c.scene);
  io::SceneConfig sc;
  sc.calib = calib;
  return std::make_unique<io::SceneSource>(std::move(script), sc, c.fps);
}

// Cameras, image folders or videos (camera.left / camera.right).
std::unique_ptr<io::StereoSource> make_device_source(const RunConfig& c) {
  const auto l = io::camera_device(c.left), r = io::camera_device(c.right);
  if (l && r) {
    io::CameraSettings s{c.width_px, c.height_px, c.camera_fps};
    return io::open_camera_pair(*l, *r, s);
  }
  std::error_code ec;
  if (fs::is_directory(c.left, ec) || c.left.find('*') != std::string::npos)
    return io::open_image_pairs(c.left, c.right, c.fps);
  return io::open_video_pair(c.left, c.right, c.fps);
}

stereo::StereoCalibration load_calibration(const RunConfig& c, cv::Size size) {
  stereo::StereoCalibration calib;
  if (c.calib_file.empty()) {
    calib = stereo::thesis_hardware();
  } else if (io::is_opencv_stereo_intrinsics(c.calib_file)) {  // made by OpenCV's stereo_calib
    calib = io::read_opencv_stereo_calibration(
        c.calib_file, c.calib_extrinsics.empty() ? c.calib_file : c.calib_extrinsics,
        size.width > 0 ? size.width : c.width_px, size.height > 0 ? size.height : c.height_px,
        c.calib_t_unit_mm);
  } else {
    calib = io::read_calibration(c.calib_file);
  }
  if (!c.calib_file.empty() && calib.angle.width_px == 0)
    calib.angle = stereo::fit_angle_model(calib);
  if (size.width > 0 && (calib.left.width_px != size.width || calib.left.height_px != size.height))
    throw ConfigError("calibration " +
                      (c.calib_file.empty() ? std::string("(thesis hardware)") : c.calib_file) +
                      " is for " + std::to_string(calib.left.width_px) + "x" +
                      std::to_string(calib.left.height_px) + " images, the source gives " +
                      std::to_string(size.width) + "x" + std::to_string(size.height));
  return calib;
}

// One view's detection in a frame record: the face found, how (tracked from the previous
// frame, or kept on the looser tracking bar), its face score and its own opening (-1 unknown).
json view_record(const vision::DetectionResult& r) {
  auto finite_or = [](double v, double unknown) { return std::isfinite(v) ? v : unknown; };
  return {{"face", r.shape_found},
          {"tracked", r.tracked},
          {"kept_weak", r.kept_weak},
          {"score", finite_or(r.face_score, -99.0)},
          {"opening", finite_or(r.opening, -1.0)}};
}

}  // namespace

// ---- the run ----
class FeedingRun {
 public:
  explicit FeedingRun(const RunOptions& o) : opt_(o), c_(o.config), arm_(c_.arm) {
    validate(c_);
    fs::create_directories(c_.out_dir);
    // The scene is rendered at the calibration's size; other sources' size is checked against
    // it (and states the image size of a calibration file that has none).
    if (!opt_.replay_dir.empty()) {
      auto rec = std::make_unique<io::RecordingSource>(opt_.replay_dir);
      replay_ = rec.get();
      source_ = std::move(rec);
      calib_ = load_calibration(c_, source_->size());
      inputs_ = read_replay_inputs((fs::path(opt_.replay_dir) / "events.jsonl").string());
      for (const ReplayInput& in : inputs_)
        if (in.kind == ReplayInput::Kind::end && opt_.max_duration_s <= 0 && in.t_s > 0)
          opt_.max_duration_s = in.t_s;
    } else if (c_.left.empty()) {
      calib_ = load_calibration(c_, {});
      source_ = make_scene_source(c_, calib_);
    } else {
      source_ = make_device_source(c_);
      calib_ = load_calibration(c_, source_->size());
    }
    scene_ = dynamic_cast<io::SceneSource*>(source_.get());
    model_ = stereo::make_model(*stereo::model_kind_from_string(c_.model), calib_);
    vision::DetectorConfig dc = vision::DetectorConfig::preset(c_.preset);
    dc.align_lip_start = c_.detector_lip_start;  // validate(): 0 unless the default preset
    if (!c_.detector_model.empty())
      dc.align_model =
          std::make_shared<const vision::AlignModel>(io::read_align_model(c_.detector_model));
    det_left_ = std::make_unique<vision::Detector>(dc);
    det_right_ = std::make_unique<vision::Detector>(dc);
    det_left_->reserve(source_->size().width, source_->size().height);
    det_right_->reserve(source_->size().width, source_->size().height);
    observer_ = std::make_unique<control::Observer>(c_.perception);
    controller_ = std::make_unique<control::Controller>(c_.controller, arm_);
    fs::path events_path = fs::path(c_.out_dir) / "events.jsonl";
    if (!opt_.record_dir.empty()) open_recording(events_path);
    events_path_ = events_path.string();
    events_.open(events_path);
    if (!events_) throw IoError(events_path.string() + " cannot be written");
    open_servo();
    if (!opt_.report_path.empty()) {
      report_ = std::make_unique<ReportData>();
      for (int k = 0; k < control::kStateCount; ++k)
        report_->state_names.emplace_back(control::to_string(static_cast<State>(k)));
    }
    if (c_.video)
      video_ = std::make_unique<VideoSink>((fs::path(c_.out_dir) / "run.avi").string(),
                                           source_->size(), 1.0 / source_->period_s());
  }

  RunResult run();

 private:
  void open_recording(fs::path& events_path);
  void poll_recording(double t);
  void apply_scene_event(io::SceneEventKind kind, int count, double t);
  void report_frame(const io::StereoFrame& f, const control::PairObservation& po,
                    const StageTimes& st);
  ReportThumb encode_thumb(std::size_t ring_slot);
  void write_report(const json& summary);
  void open_servo();
  arm::JointAngles read_arm_pose();
  void home_first();
  void loop_sim();
  void loop_live();
  void handle_frame(io::StereoFrame& f, double t);
  void tick(double t);
  void step_controller(const control::Input& in);
  void apply_output(const control::Output& out, double t);
  void apply_scene_events(double t);
  void send(const arm::ServoCounts& counts, double t);
  void note_truth(const io::StereoFrame& f);
  void note_transition(const control::Event& e);
  // Its parts: a safety event that repeats the last one on the next frames (merged into it:
  // true), a new one (with the moment the truth showed it, and its thumbnails in the report),
  // the bites' records.
  bool repeats_last_safety(const control::Event& e);
  void note_safety(const control::Event& e);
  double safety_shown_s(const control::Event& e) const;
  void report_safety(const SafetyRecord& s);
  void note_bite(const control::Event& e);
  void note_tip(double t);
  void publish(const io::StereoFrame& f, const control::PairObservation& po,
               const vision::DetectionResult& dl, const vision::DetectionResult& dr,
               const StageTimes& st);
  void poll_view();
  void annotate(const io::StereoFrame& f, const control::PairObservation& po,
                const vision::DetectionResult& dl, const vision::DetectionResult& dr);
  void status_line(double t, bool final_line = false);
  void sample_memory(double t, bool force = false);
  bool finished(double t);
  arm::PlanarPointMm true_tip();
  std::optional<arm::ArmPointMm> true_mouth_arm() const;
  void update_spoon();
  void mask_spoon(control::ViewFeatures& left, control::ViewFeatures& right) const;
  json summary_json(double t_end);
  // Its parts: the bites, the safety events, the stage times' percentiles, the servo link
  // (which adds the board's positions outside the limits to outside_limits_).
  json bites_json() const;
  json safety_json() const;
  json stage_times_json() const;
  json servo_json();
  void log(const json& j) { events_ << j.dump() << '\n'; }

  RunOptions opt_;
  RunConfig c_;
  arm::Arm arm_;
  stereo::StereoCalibration calib_;
  std::unique_ptr<io::StereoSource> source_;
  io::SceneSource* scene_ = nullptr;
  std::unique_ptr<stereo::StereoModel> model_;
  std::unique_ptr<vision::Detector> det_left_, det_right_;
  vision::DetectionResult res_left_, res_right_;
  vision::FaceTrack track_left_, track_right_;
  std::unique_ptr<control::Observer> observer_;
  std::unique_ptr<control::Controller> controller_;
  std::unique_ptr<control::MotionExecutor> exec_;
  std::unique_ptr<servo::SimBoard> board_;
  std::unique_ptr<servo::TermiosSerialPort> port_;
  std::unique_ptr<servo::ServoBus> bus_;
  std::unique_ptr<VideoSink> video_;
  std::unique_ptr<io::RecordingWriter> recorder_;
  io::RecordingSource* replay_ = nullptr;
  std::vector<ReplayInput> inputs_;
  std::size_t next_input_ = 0;
  std::string events_path_;
  bool events_error_reported_ = false;
  // The report (opt_.report_path): samples, state changes, safety events with thumbnails
  // (a ring of the last pairs, small).
  std::unique_ptr<ReportData> report_;
  struct Thumb {
    cv::Mat image;
    std::int64_t frame = -1;
    double t_s = 0;
  };
  std::array<Thumb, 3> thumb_ring_{};
  std::size_t thumb_next_ = 0;
  std::int64_t report_count_ = 0;
  int last_report_state_ = -1;
  std::ofstream events_;
  RunSnapshot snapshot_;

  std::atomic<double> sim_t_{0.0};
  std::atomic<int> board_outside_{0};
  double t_ = 0.0;
  std::int64_t frame_index_ = -1;
  std::size_t first_pending_safety_ = 0;  // safety_[i] for i >= this may await their response
  std::int64_t last_seen_index_ = -1;
  double last_frame_t_ = -1.0;
  double busy_until_ = -1.0;
  control::Command pending_ = control::Command::none;
  bool servo_fault_ = false;
  bool ending_ = false;
  double end_deadline_ = 0.0;
  std::size_t next_scene_event_ = 0;
  double wall_start_ = 0.0;
  double last_status_wall_ = 0.0;
  bool tty_ = false;

  // counters and records
  int frames_seen_ = 0, frames_processed_ = 0, frames_dropped_ = 0, frames_without_pair_ = 0;
  int commands_sent_ = 0, command_faults_ = 0, outside_limits_ = 0;
  double last_command_t_ = -1.0;
  // Stage times of every processed pair, in fixed memory (a long run's memory stays flat).
  std::array<TimeHistogram, 5> stage_hist_{};
  StageTimes last_times_{};
  struct MemorySample {
    double t_s;
    long private_dirty_kb, rss_kb;
  };
  std::vector<MemorySample> memory_;
  double next_memory_t_ = 0.0;
  std::vector<BiteRecord> bites_;
  std::vector<SafetyRecord> safety_;
  std::vector<json> refusals_;
  double last_refusal_t_ = -1.0;
  TruthWatch truth_;
  double stale_shown_s_ = -1;
  control::PairObservation last_obs_;
  std::optional<arm::ArmPointMm> aim_truth_;
  double moved_shown_s_ = -1;
  double fault_cmd_s_ = -1;
  double estop_s_ = -1;
  int perception_no_face_since_ = -1;
  double perception_no_face_t_ = -1, perception_head_down_t_ = -1;
};

// The recording folder: the writer, the configuration and calibration in force, and the event
// log (the run's events.jsonl lives there; out_dir gets a link to it).
void FeedingRun::open_recording(fs::path& events_path) {
  io::RecordingWriterOptions ro;
  ro.dir = opt_.record_dir;
  ro.slots = opt_.record_slots;
  // On simulated time that is not paced there is no deadline: wait for the writer, so that
  // such a recording holds every pair. Otherwise (cameras, paced runs) never wait: drop.
  ro.wait_when_full = !source_->live() && !c_.realtime;
  ro.source = source_->describe();
  ro.live = source_->live();
  ro.size = source_->size();
  ro.period_s = source_->period_s();
  recorder_ = std::make_unique<io::RecordingWriter>(ro);
  const fs::path dir(opt_.record_dir);
  {
    RunConfig rc = c_;
    rc.calib_file = c_.calib_file.empty() ? "" : "calib.yaml";  // the copy beside it
    rc.calib_extrinsics.clear();
    rc.calib_t_unit_mm = 0.0;
    // The model by its absolute path: a replay from another folder reads the same file.
    if (!c_.detector_model.empty()) rc.detector_model = fs::absolute(c_.detector_model).string();
    std::ofstream cfg(dir / "config.toml");
    cfg << config_toml(rc);
    if (!cfg.flush()) throw IoError((dir / "config.toml").string() + ": cannot be written");
  }
  io::write_calibration((dir / "calib.yaml").string(), calib_);
  const fs::path rec_events = dir / "events.jsonl";
  std::error_code ec;
  if (fs::weakly_canonical(rec_events, ec) != fs::weakly_canonical(events_path, ec)) {
    fs::remove(events_path, ec);
    fs::create_symlink(fs::absolute(rec_events, ec), events_path, ec);
  }
  events_path = rec_events;
}

// A write error of the recorder (at most one a second) or of the event log: stderr, the log.
void FeedingRun::poll_recording(double t) {
  std::string msg;
  if (recorder_ && recorder_->take_error(msg)) {
    std::fprintf(stderr, "mealassist run: recording: %s (the run goes on; pairs are lost)\n",
                 msg.c_str());
    log({{"t", t}, {"type", "recording"}, {"error", msg}});
  }
  if (!events_error_reported_ && !events_.good()) {
    events_error_reported_ = true;
    std::fprintf(stderr,
                 "mealassist run: %s: cannot be written any more (disk full or file too large); "
                 "the run goes on\n",
                 events_path_.c_str());
  }
}

ReportThumb FeedingRun::encode_thumb(std::size_t slot) {
  ReportThumb th;
  const Thumb& t = thumb_ring_[slot];
  th.frame = t.frame;
  th.t_s = t.t_s;
  std::vector<uchar> buf;
  if (!t.image.empty() && cv::imencode(".jpg", t.image, buf, {cv::IMWRITE_JPEG_QUALITY, 75}))
    th.jpeg_base64 = base64(buf.data(), buf.size());
  return th;
}

// One processed pair into the report: its thumbnail (into the ring, and to the safety events
// still waiting for the pairs after them), the plotted values, the latency.
void FeedingRun::report_frame(const io::StereoFrame& f, const control::PairObservation& po,
                              const StageTimes& st) {
  ReportData& r = *report_;
  Thumb& th = thumb_ring_[thumb_next_];
  const int w = 160, h = std::max(1, f.left.rows * 160 / std::max(1, f.left.cols));
  th.image.create(h, 2 * w, CV_8UC3);
  cv::Mat lhs = th.image(cv::Rect(0, 0, w, h)), rhs = th.image(cv::Rect(w, 0, w, h));
  cv::resize(f.left, lhs, lhs.size(), 0, 0, cv::INTER_AREA);
  cv::resize(f.right, rhs, rhs.size(), 0, 0, cv::INTER_AREA);
  th.frame = f.index;
  th.t_s = f.t_s;
  const std::size_t slot = thumb_next_;
  thumb_next_ = (thumb_next_ + 1) % thumb_ring_.size();
  for (ReportSafety& s : r.safety)
    if (s.thumbs_after_wanted > 0) {
      s.thumbs.push_back(encode_thumb(slot));
      --s.thumbs_after_wanted;
    }
  ReportSample smp;
  smp.t_s = f.t_s;
  smp.mouth_valid = po.obs.mouth_valid;
  smp.x_mm = static_cast<float>(po.obs.mouth_cam_mm.x_mm);
  smp.y_mm = static_cast<float>(po.obs.mouth_cam_mm.y_mm);
  smp.z_mm = static_cast<float>(po.obs.mouth_cam_mm.z_mm);
  smp.opening = std::isfinite(po.obs.opening) ? static_cast<float>(po.obs.opening) : -1.0f;
  smp.has_truth = f.has_truth;
  smp.truth_opening = static_cast<float>(f.truth.opening_ratio);
  smp.truth_z_mm = static_cast<float>(f.truth.mouth_rig_mm.z_mm);
  smp.state = static_cast<std::uint8_t>(controller_->state());
  r.add_sample(smp, report_count_++);
  r.add_latency(st.total_ms);
}

void FeedingRun::open_servo() {
  if (c_.port == "sim") {
    servo::SimConfig sc;
    sc.protocol = c_.bus.protocol;
    sc.baud = c_.bus.baud;
    sc.ids = c_.bus.ids;
    // The simulated arm starts parked at home (a real arm is read back and brought home slowly).
    const arm::JointTarget home = arm_.solve_planar(c_.motion.home_tip_mm);
    if (home.ok())
      for (int j = 0; j < arm::kJointCount; ++j)
        sc.start_positions[c_.bus.ids[static_cast<std::size_t>(j)]] = home.counts[j];
    // Every frame the board receives is checked against the safe range as it arrives (ICS
    // position commands: 0x80 | id, then the 14-bit position; 0 = free).
    sc.on_frame = [this](const servo::Bytes& fr) {
      if (c_.bus.protocol != servo::Protocol::kIcs || fr.size() != 3 || (fr[0] & 0xE0) != 0x80)
        return;
      const int pos = (fr[1] << 7) | fr[2];
      if (pos != 0 && !c_.bus.safe.contains(pos)) board_outside_.fetch_add(1);
    };
    std::function<double()> clock;
    if (!source_->live()) clock = [this] { return sim_t_.load(); };
    board_ = std::make_unique<servo::SimBoard>(sc, clock);
    port_ = std::make_unique<servo::TermiosSerialPort>(board_->port_path(), c_.bus.baud);
  } else {
    port_ = std::make_unique<servo::TermiosSerialPort>(c_.port, c_.bus.baud);
  }
  servo::BusConfig bus = c_.bus;
  // The simulated board on simulated time: its replies come over a pseudo-terminal on this
  // machine, whose load is no servo fault (the time waited is wall time, not run time).
  if (board_ && !source_->live())
    bus.reply_timeout = std::max(bus.reply_timeout, std::chrono::microseconds(250000));
  bus_ = servo::make_bus(*port_, bus);
  bus_->set_logger([this](const servo::CommandRecord& r) {
    json j{{"t", t_},
           {"frame", frame_index_},
           {"type", "servo"},
           {"op", std::string(servo::to_string(r.op))},
           {"attempt", r.attempt},
           {"fault", std::string(servo::to_string(r.fault))},
           {"tx", servo::to_hex(r.tx)},
           {"round_trip_us", r.round_trip.count()}};
    json targets = json::array();
    for (const auto& tg : r.targets) targets.push_back({tg.id, tg.counts});
    j["targets"] = targets;
    if (!r.detail.empty()) j["detail"] = r.detail;
    log(j);
  });
}

arm::JointAngles FeedingRun::read_arm_pose() {
  arm::ServoCounts counts;
  for (int j = 0; j < arm::kJointCount; ++j) {
    const int id = c_.bus.ids[static_cast<std::size_t>(j)];
    const servo::BusResult r = bus_->read_position(id);
    if (!r.ok() || !r.position_counts)
      throw DeviceError(
          "servo " + std::to_string(id) + " on " + port_->name() +
          ": its position cannot be read (" + r.detail +
          "); nothing was moved. Check power and wiring, then `mealassist servo ping`.");
    counts.counts[static_cast<std::size_t>(j)] = *r.position_counts;
  }
  const arm::JointAngles q = arm_.angles_from_counts(counts);
  const arm::JointTarget chk = arm_.check(q);
  if (!chk.ok())
    throw DeviceError("the arm stands outside its limits (" +
                      std::string(arm::to_string(chk.reason)) + ", joint " +
                      std::to_string(chk.joint) + "); nothing was moved: bring it inside by hand");
  return q;
}

void FeedingRun::home_first() {
  exec_ = std::make_unique<control::MotionExecutor>(arm_, c_.motion, read_arm_pose());
  control::MotionGoal g{control::MotionKind::home, 0, {}, c_.controller.release_speed_mm_s};
  const control::MotionStatus s = exec_->start(g, t_);
  if (s.refused)
    throw DeviceError(std::string("the arm cannot be brought home from where it stands (") +
                      arm::to_string(s.refusal) + "); nothing was moved");
  log({{"t", t_}, {"type", "homing"}});
}

void FeedingRun::send(const arm::ServoCounts& counts, double t) {
  std::array<servo::ServoTarget, arm::kJointCount> targets{};
  for (int j = 0; j < arm::kJointCount; ++j) {
    targets[static_cast<std::size_t>(j)] = {c_.bus.ids[static_cast<std::size_t>(j)], counts[j]};
    if (!c_.bus.safe.contains(counts[j])) ++outside_limits_;  // never: the arm checked them
  }
  const std::vector<servo::BusResult> res = bus_->move_many(targets);
  ++commands_sent_;
  last_command_t_ = t;
  // The outcomes waiting for their first command: every event since the last command.
  for (std::size_t i = first_pending_safety_; i < safety_.size(); ++i) {
    SafetyRecord& sr = safety_[i];
    if (sr.response_pending && sr.outcome != control::Outcome::hold) {
      sr.response_s = t;
      sr.response_pending = false;
    }
  }
  first_pending_safety_ = safety_.size();
  // Only the latest bite can still wait for its approach or withdrawal command.
  if (!bites_.empty() && !bites_.back().done) {
    BiteRecord& b = bites_.back();
    if (b.approach_cmd_s < 0 && b.open_truth_s >= -0.5 &&
        controller_->state() == State::approaching)
      b.approach_cmd_s = t;
    if (b.withdraw_cmd_s < 0 && (b.close_truth_s >= 0 || b.close_pending) &&
        controller_->state() == State::retracting)
      b.withdraw_cmd_s = t;
  }
  for (const auto& r : res) {
    if (!r.ok()) {
      ++command_faults_;
      servo_fault_ = true;
      fault_cmd_s_ = t;
    }
  }
}

void FeedingRun::step_controller(const control::Input& in) {
  const control::Output out = controller_->step(in);
  apply_output(out, in.t_s);
  if (report_ && static_cast<int>(controller_->state()) != last_report_state_) {
    last_report_state_ = static_cast<int>(controller_->state());
    if (report_->states.size() < 100000)
      report_->states.emplace_back(report_->states.empty() ? 0.0 : in.t_s,
                                   static_cast<std::uint8_t>(last_report_state_));
  }
}

void FeedingRun::apply_output(const control::Output& out, double t) {
  for (const control::Event& e : out.event_list()) {
    json j{{"t", t},
           {"frame", frame_index_},
           {"type", "controller"},
           {"event", e.kind == control::EventKind::transition       ? "transition"
                     : e.kind == control::EventKind::baseline_ready ? "baseline_ready"
                     : e.kind == control::EventKind::target_refused ? "target_refused"
                                                                    : "bite_done"},
           {"from", std::string(control::to_string(e.from))},
           {"to", std::string(control::to_string(e.to))},
           {"trigger", std::string(control::to_string(e.trigger))}};
    if (e.kind == control::EventKind::target_refused) {
      j["refusal"] = arm::to_string(e.refusal);
      // One entry per episode: the same refusal repeats on every frame the mouth stays open.
      if (refusals_.empty() || t - last_refusal_t_ > 0.25 ||
          refusals_.back()["refusal"] != j["refusal"])
        refusals_.push_back(j);
      last_refusal_t_ = t;
    }
    if (e.kind == control::EventKind::baseline_ready) {
      j["closed"] = e.value1;
      j["open"] = e.value2;
      j["learned"] = controller_->baseline().learned;
    }
    log(j);
    if (opt_.view && snapshot_.new_events.size() < 64) snapshot_.new_events.push_back(j.dump());
    if (e.kind == control::EventKind::transition) note_transition(e);
    if (e.kind == control::EventKind::target_refused) note_transition(e);
  }
  if (out.new_goal) {
    const control::MotionStatus s = exec_->start(out.goal, t);
    log({{"t", t},
         {"frame", frame_index_},
         {"type", "goal"},
         {"kind", std::string(control::to_string(out.goal.kind))},
         {"id", out.goal.id},
         {"tip", {out.goal.tip_mm.x_mm, out.goal.tip_mm.y_mm}},
         {"refused", s.refused},
         {"refusal", arm::to_string(s.refusal)},
         {"stop_first", s.stop_first}});
    if (out.goal.kind == control::MotionKind::standoff) aim_truth_ = true_mouth_arm();
  }
}

bool is_safety(Trigger t) {
  switch (t) {
    case Trigger::face_lost:
    case Trigger::head_down:
    case Trigger::head_moved:
    case Trigger::camera_stale:
    case Trigger::servo_fault:
    case Trigger::out_of_plane:
    case Trigger::unreachable:
    case Trigger::cmd_estop:
      return true;
    default:
      return false;
  }
}

void FeedingRun::note_transition(const control::Event& e) {
  const bool closing_fault =
      e.trigger == Trigger::mouth_closed_confirmed &&
      (e.from == State::approaching || e.from == State::pausing || e.from == State::entering);
  if (is_safety(e.trigger) || closing_fault) {
    if (repeats_last_safety(e)) return;
    note_safety(e);
  }
  if (e.kind != control::EventKind::transition) return;
  note_bite(e);
}

bool FeedingRun::repeats_last_safety(const control::Event& e) {
  const double t = e.t_s;
  if (!safety_.empty() && safety_.back().trigger == e.trigger && safety_.back().from == e.from &&
      e.from == e.to && t - safety_.back().last_t_s < 0.25) {
    safety_.back().last_t_s = t;  // the same refusal again on the next frames: one event
    ++safety_.back().repeats;
    return true;
  }
  return false;
}

void FeedingRun::note_safety(const control::Event& e) {
  const double t = e.t_s;
  SafetyRecord s;
  s.last_t_s = t;
  s.t_s = t;
  s.frame = frame_index_;
  s.trigger = e.trigger;
  s.from = e.from;
  s.to = e.to;
  for (const control::Transition& tr : control::transition_table())
    if (tr.from == e.from && tr.trigger == e.trigger) s.outcome = tr.outcome;
  if (e.kind == control::EventKind::target_refused) s.outcome = control::Outcome::stay;
  s.shown_s = safety_shown_s(e);
  if (s.outcome == control::Outcome::hold || s.outcome == control::Outcome::stay) {
    s.response_s = (s.outcome == control::Outcome::hold) ? std::max(t, last_command_t_) : t;
  } else {
    s.response_pending = true;
  }
  safety_.push_back(s);
  report_safety(s);
}

double FeedingRun::safety_shown_s(const control::Event& e) const {
  const double t = e.t_s;
  double shown = -1;
  auto recent = [t](double at) { return at >= 0 && at <= t + 1e-9 && t - at < 1.5 ? at : -1.0; };
  // The frame that shows it: the truth's first sign of a fault (whichever rule perception
  // caught it by), else the trigger's own moment.
  const double truth_fault = std::max(
      {recent(truth_.face_lost_at), recent(truth_.corrupt_at), recent(truth_.head_down_at)});
  switch (e.trigger) {
    case Trigger::face_lost:
      // A face still in view but lost (a head pitched further down than the detector finds):
      // timed from the truth's head-down moment when there is one.
      shown = std::max(recent(truth_.face_lost_at), recent(truth_.corrupt_at));
      if (shown < 0) shown = recent(truth_.head_down_at);
      if (shown < 0) shown = perception_no_face_t_;
      break;
    case Trigger::head_down:
      shown = recent(truth_.head_down_at);
      if (shown < 0) shown = perception_head_down_t_;
      break;
    case Trigger::head_moved:
      shown = moved_shown_s_ >= 0 ? moved_shown_s_ : t;
      break;
    case Trigger::out_of_plane:
      shown = e.from == State::waiting ? t : truth_fault;
      break;
    case Trigger::camera_stale:
      shown = stale_shown_s_;
      break;
    case Trigger::servo_fault:
      shown = fault_cmd_s_;
      break;
    case Trigger::cmd_estop:
      shown = estop_s_ >= 0 ? estop_s_ : t;
      break;
    case Trigger::mouth_closed_confirmed:
      shown = recent(truth_.closed_at);
      break;
    default:
      shown = t;
      break;
  }
  if (shown < 0) shown = truth_fault >= 0 ? truth_fault : t;
  return shown;
}

void FeedingRun::report_safety(const SafetyRecord& s) {
  if (!report_) return;
  ReportSafety rs;
  rs.t_s = s.t_s;
  rs.frame = s.frame;
  if (report_->safety.size() < 24) {                        // thumbnails of the first 24 events
    for (std::size_t k = 0; k < thumb_ring_.size(); ++k) {  // the ring, oldest first
      const std::size_t slot = (thumb_next_ + k) % thumb_ring_.size();
      if (thumb_ring_[slot].frame >= 0) rs.thumbs.push_back(encode_thumb(slot));
    }
    rs.thumbs_after_wanted = 2;
  }
  report_->safety.push_back(std::move(rs));
}

void FeedingRun::note_bite(const control::Event& e) {
  const double t = e.t_s;
  // Bites: an approach starts one; the standoff and entry errors and reaction times fill it.
  if (e.to == State::approaching && e.from == State::waiting) {
    BiteRecord b;
    b.number = static_cast<int>(bites_.size()) + 1;
    b.open_truth_s = truth_.have ? truth_.open_at : t;
    bites_.push_back(b);
  }
  if (bites_.empty()) return;
  BiteRecord& b = bites_.back();
  if (e.from == State::pausing && e.to == State::entering && truth_.have && board_) {
    const auto m = true_mouth_arm();
    if (m) {
      const arm::PlanarPointMm tip = true_tip();
      b.standoff_dx_mm = tip.x_mm - m->x_mm;
      b.standoff_dy_mm = tip.y_mm - (m->y_mm - c_.controller.standoff_mm);
      b.standoff_error_mm = std::hypot(b.standoff_dx_mm, b.standoff_dy_mm);
      b.standoff_height_mm = m->z_mm;
    }
  }
  if (e.from == State::in_mouth && e.to == State::retracting) {
    // The true closing that this answers: the last one, or (when the arm responded while the
    // mouth was still closing, before it crossed the closed threshold) the next one.
    b.close_truth_s = !truth_.have ? t : (truth_.mouth_open ? -1.0 : truth_.closed_at);
    b.close_pending = truth_.have && truth_.mouth_open;
    if (std::isfinite(b.deepest_y_mm))
      b.entry_error_mm = std::hypot(b.deepest_x_err_mm, b.deepest_y_mm - b.deepest_expected_y_mm);
  }
  if (e.to == State::waiting && e.from == State::retracting && b.entry_error_mm >= 0) b.done = true;
}

arm::PlanarPointMm FeedingRun::true_tip() {
  arm::ServoCounts counts;
  for (int j = 0; j < arm::kJointCount; ++j)
    counts.counts[static_cast<std::size_t>(j)] =
        board_->position(c_.bus.ids[static_cast<std::size_t>(j)]);
  return arm_.forward(arm_.angles_from_counts(counts)).tip;
}

std::optional<arm::ArmPointMm> FeedingRun::true_mouth_arm() const {
  if (!truth_.have) return std::nullopt;
  return arm_.config().camera_to_arm.apply(truth_.last.mouth_rig_mm);
}

void FeedingRun::note_tip(double t) {
  (void)t;
  if (!board_ || !truth_.have || bites_.empty()) return;
  const State s = controller_->state();
  if (s != State::entering && s != State::in_mouth) return;
  BiteRecord& b = bites_.back();
  const arm::PlanarPointMm tip = true_tip();
  const auto m = true_mouth_arm();
  if (m && tip.y_mm > b.deepest_y_mm) {
    b.deepest_y_mm = tip.y_mm;
    b.deepest_expected_y_mm = m->y_mm + c_.controller.entry_depth_mm;
    b.deepest_x_err_mm = tip.x_mm - m->x_mm;
  }
}

void FeedingRun::update_spoon() {
  if (!scene_ || !board_) return;
  arm::ServoCounts counts;
  for (int j = 0; j < arm::kJointCount; ++j)
    counts.counts[static_cast<std::size_t>(j)] =
        board_->position(c_.bus.ids[static_cast<std::size_t>(j)]);
  const arm::ArmPose p = arm_.forward(arm_.angles_from_counts(counts));
  io::SpoonPose sp;
  sp.present = true;
  for (const arm::PlanarPointMm& q : {arm::PlanarPointMm{0, 0}, p.elbow, p.wrist, p.tip}) {
    sp.points.push_back(arm_.config().camera_to_arm.inverse(arm::ArmPointMm{q.x_mm, q.y_mm, 0.0}));
  }
  scene_->set_spoon(sp);
}

// The arm's links and the spoon where they were last commanded, as bands in both images, with
// a margin: the patch match leaves those pixels out. Sizes: links 6 mm in radius, the spoon's
// handle 2.5 mm and its bowl 35 x 22 mm at the tip, each with 2 mm to spare.
void FeedingRun::mask_spoon(control::ViewFeatures& left, control::ViewFeatures& right) const {
  constexpr double kMarginMm = 2.0, kLinkMm = 6.0, kHandleMm = 2.5, kBowlHalfWidthMm = 11.0,
                   kBowlLengthMm = 35.0;
  const arm::ArmPose p = arm_.forward(exec_->commanded());
  const double dir = p.tool_angle_rad;
  const arm::PlanarPointMm bowl_back{p.tip.x_mm - kBowlLengthMm * std::cos(dir),
                                     p.tip.y_mm - kBowlLengthMm * std::sin(dir)};
  struct Part {
    arm::PlanarPointMm a, b;
    double radius_mm;
  };
  const Part parts[] = {{{0, 0}, p.elbow, kLinkMm},
                        {p.elbow, p.wrist, kLinkMm},
                        {p.wrist, p.tip, kHandleMm},
                        {bowl_back, p.tip, kBowlHalfWidthMm}};
  left.mask_count = right.mask_count = 0;
  for (const Part& part : parts) {
    const auto ca = arm_.config().camera_to_arm.inverse({part.a.x_mm, part.a.y_mm, 0.0});
    const auto cb = arm_.config().camera_to_arm.inverse({part.b.x_mm, part.b.y_mm, 0.0});
    const stereo::StereoProjection pa = model_->project(ca);
    const stereo::StereoProjection pb = model_->project(cb);
    if (!pa.visible || !pb.visible) continue;
    const double z = std::max(50.0, std::min(ca.z_mm, cb.z_mm));
    const double r = calib_.left.fx_px * (part.radius_mm + kMarginMm) / z;
    left.mask[static_cast<std::size_t>(left.mask_count++)] = {
        {pa.left.x_px, pa.left.y_px}, {pb.left.x_px, pb.left.y_px}, r};
    right.mask[static_cast<std::size_t>(right.mask_count++)] = {
        {pa.right.x_px, pa.right.y_px}, {pb.right.x_px, pb.right.y_px}, r};
  }
}

void FeedingRun::note_truth(const io::StereoFrame& f) {
  if (!f.has_truth) return;
  const io::SceneTruth& tr = f.truth;
  const double t = f.t_s;
  const bool head_down = tr.pose.pitch_deg >= c_.perception.head_down_pitch_deg;
  if (truth_.have) {
    if (truth_.face_visible && !tr.face_visible) truth_.face_lost_at = t;
    if (!truth_.mouth_open && tr.mouth_open) truth_.open_at = t;
    if (truth_.mouth_open && !tr.mouth_open) {
      truth_.closed_at = t;
      if (!bites_.empty() && bites_.back().close_pending &&
          t - bites_.back().withdraw_cmd_s < 1.0) {
        bites_.back().close_truth_s = t;
        bites_.back().close_pending = false;
      }
    }
    if (!truth_.head_down && head_down) truth_.head_down_at = t;
    if (!truth_.corrupt && f.corrupt) truth_.corrupt_at = t;
  } else if (tr.mouth_open) {
    truth_.open_at = t;
  }
  truth_.have = true;
  truth_.face_visible = tr.face_visible;
  truth_.mouth_open = tr.mouth_open;
  truth_.head_down = head_down;
  truth_.corrupt = f.corrupt;
  truth_.last = tr;
  if (aim_truth_ && moved_shown_s_ < 0) {
    const auto m = true_mouth_arm();
    if (m && std::hypot(m->x_mm - aim_truth_->x_mm, m->y_mm - aim_truth_->y_mm,
                        m->z_mm - aim_truth_->z_mm) > c_.controller.head_move_limit_mm)
      moved_shown_s_ = t;
  }
  if (controller_->state() == State::waiting) {
    aim_truth_.reset();
    moved_shown_s_ = -1;
  }
}

void FeedingRun::handle_frame(io::StereoFrame& f, double t) {
  ++frames_seen_;
  // Pairs the source never delivered (a stalled camera, lost transfers): gaps in its numbering.
  if (last_seen_index_ >= 0 && f.index > last_seen_index_ + 1)
    frames_without_pair_ += static_cast<int>(f.index - last_seen_index_ - 1);
  last_seen_index_ = f.index;
  if (t < busy_until_) {  // still busy with the previous pair: drop, never queue
    ++frames_dropped_;
    return;
  }
  frame_index_ = f.index;
  if (recorder_) recorder_->push(f);
  note_truth(f);
  StageTimes st;
  const double w0 = wall_s();
  // Each camera's previous face starts its search (vision::FaceTrack).
  det_left_->detect(io::view_of(f.left), track_left_, res_left_);
  track_left_ = vision::next_track(res_left_, track_left_);
  const double w1 = wall_s();
  det_right_->detect(io::view_of(f.right), track_right_, res_right_);
  track_right_ = vision::next_track(res_right_, track_right_);
  const double w2 = wall_s();
  const vision::DetectionResult& dl = res_left_;
  const vision::DetectionResult& dr = res_right_;
  const vision::RgbView lv = io::view_of(f.left), rv = io::view_of(f.right);
  control::ViewFeatures fl = control::features_of(dl), fr = control::features_of(dr);
  fl.image = &lv;
  fr.image = &rv;
  mask_spoon(fl, fr);
  const control::PairObservation po = observer_->update(t, fl, fr, *model_);
  const double w3 = wall_s();
  if (!po.obs.face && perception_no_face_since_ < 0) {
    perception_no_face_since_ = static_cast<int>(f.index);
    perception_no_face_t_ = t;
  }
  if (po.obs.face) perception_no_face_since_ = -1;
  if (po.obs.head_down && perception_head_down_t_ < 0) perception_head_down_t_ = t;
  if (!po.obs.head_down) perception_head_down_t_ = -1;
  control::Input in;
  in.t_s = t;
  in.has_frame = true;
  in.frame = po.obs;
  in.command = std::exchange(pending_, control::Command::none);
  in.motion = exec_->status();
  in.servo_fault = std::exchange(servo_fault_, false);
  step_controller(in);
  const double w4 = wall_s();
  st.detect_left_ms = (w1 - w0) * 1e3;
  st.detect_right_ms = (w2 - w1) * 1e3;
  st.observe_ms = (w3 - w2) * 1e3;
  st.control_ms = (w4 - w3) * 1e3;
  st.total_ms = (w4 - w0) * 1e3;
  stage_hist_[0].add(st.detect_left_ms);
  stage_hist_[1].add(st.detect_right_ms);
  stage_hist_[2].add(st.observe_ms);
  stage_hist_[3].add(st.control_ms);
  stage_hist_[4].add(st.total_ms);
  last_times_ = st;
  ++frames_processed_;
  last_frame_t_ = t;
  last_obs_ = po;
  // Paced runs: the next pair due before this one is done is dropped. On simulated time as
  // fast as possible (--fast) the processing takes no simulated time, so results do not
  // depend on the machine's load.
  if (!source_->live() && c_.realtime) busy_until_ = t + (w4 - w0);
  json rec{
      {"t", t},
      {"frame", f.index},
      {"type", "frame"},
      {"verdict", std::string(control::to_string(po.verdict))},
      {"mouth", {po.obs.mouth_cam_mm.x_mm, po.obs.mouth_cam_mm.y_mm, po.obs.mouth_cam_mm.z_mm}},
      {"opening", std::isfinite(po.obs.opening) ? po.obs.opening : -1.0},
      {"lip_gap_mm", std::isfinite(po.lip_gap_mm) ? po.lip_gap_mm : -1.0},
      {"epipolar_px", po.epipolar_px},
      {"match", po.match_score},
      {"mouth_px", {fl.mouth.x, fl.mouth.y, fr.mouth.x, fr.mouth.y}},
      {"views", {view_record(dl), view_record(dr)}},
      {"state", std::string(control::to_string(controller_->state()))},
      {"ms", st.total_ms}};
  if (f.has_truth) {  // the scene's truth beside what perception made of it (never fed back)
    const auto& m = f.truth.mouth_rig_mm;
    rec["truth"] = {{"mouth", {m.x_mm, m.y_mm, m.z_mm}},
                    {"opening", f.truth.opening_ratio},
                    {"open", f.truth.mouth_open},
                    {"visible", f.truth.face_visible}};
  }
  log(rec);
  if (report_) report_frame(f, po, st);
  if (video_) annotate(f, po, dl, dr);
  if (opt_.view) publish(f, po, dl, dr, st);
}

void FeedingRun::publish(const io::StereoFrame& f, const control::PairObservation& po,
                         const vision::DetectionResult& dl, const vision::DetectionResult& dr,
                         const StageTimes& st) {
  RunSnapshot& s = snapshot_;
  s.t_s = f.t_s;
  s.frame = f.index;
  s.left = f.left;
  s.right = f.right;
  s.shape_found = {dl.shape_found, dr.shape_found};
  s.shape = {dl.shape, dr.shape};
  s.observation = po;
  s.state = controller_->state();
  s.bites = controller_->bites_completed();
  s.commanded = exec_->commanded();
  const arm::JointTarget chk = arm_.check(s.commanded);
  s.counts = chk.counts;
  s.sim_board = board_ != nullptr;
  s.fps = frames_processed_ / std::max(1e-3, f.t_s);
  s.dropped = frames_dropped_;
  s.latency_ms = st.total_ms;
  opt_.view->on_frame(s);
  s.new_events.clear();
}

void FeedingRun::poll_view() {
  if (!opt_.view) return;
  if (const auto cmd = opt_.view->take_command()) {
    pending_ = *cmd;
    log({{"t", t_},
         {"type", "command"},
         {"command", std::string(control::to_string(*cmd))},
         {"from", "view"}});
  }
  if (const auto change = opt_.view->take_settings()) {
    control::ControllerConfig c = controller_->config();
    if (change->approach_speed_mm_s) c.approach_speed_mm_s = *change->approach_speed_mm_s;
    if (change->entry_speed_mm_s) c.entry_speed_mm_s = *change->entry_speed_mm_s;
    if (change->standoff_mm) c.standoff_mm = *change->standoff_mm;
    if (change->pause_s) c.pause_s = *change->pause_s;
    try {
      controller_->set_config(c);
      opt_.view->settings_result(true, "applied");
      log({{"t", t_}, {"type", "settings"}, {"applied", true}});
    } catch (const ConfigError& e) {
      opt_.view->settings_result(false, e.what());
      log({{"t", t_}, {"type", "settings"}, {"applied", false}, {"why", e.what()}});
    }
  }
}

void FeedingRun::tick(double t) {
  poll_view();
  poll_recording(t);
  if (last_frame_t_ >= 0 && t - last_frame_t_ > source_->period_s() * 1.5 &&
      stale_shown_s_ < last_frame_t_)
    stale_shown_s_ = last_frame_t_ + source_->period_s();
  control::Input in;
  in.t_s = t;
  in.command = std::exchange(pending_, control::Command::none);
  in.motion = exec_->status();
  in.servo_fault = std::exchange(servo_fault_, false);
  step_controller(in);
  const control::MotionTick mt = exec_->tick(t);
  if (mt.send && controller_->state() != State::stopped) send(mt.counts, t);
  if (servo_fault_) {  // react to a failed command at once
    control::Input f;
    f.t_s = t;
    f.motion = exec_->status();
    f.servo_fault = std::exchange(servo_fault_, false);
    step_controller(f);
  }
  note_tip(t);
}

void FeedingRun::apply_scene_events(double t) {
  // A replay: the recorded run's scene events and dashboard commands at their times.
  while (next_input_ < inputs_.size() && inputs_[next_input_].t_s <= t + 1e-9) {
    const ReplayInput& in = inputs_[next_input_++];
    if (in.kind == ReplayInput::Kind::command) {
      for (int k = 0; k <= static_cast<int>(control::Command::release); ++k)
        if (control::to_string(static_cast<control::Command>(k)) == in.name)
          pending_ = static_cast<control::Command>(k);
      log({{"t", t}, {"type", "command"}, {"command", in.name}, {"from", "recording"}});
    } else if (in.kind == ReplayInput::Kind::scene_event) {
      for (int k = 0; k <= static_cast<int>(io::SceneEventKind::release); ++k)
        if (io::to_string(static_cast<io::SceneEventKind>(k)) == in.name)
          apply_scene_event(static_cast<io::SceneEventKind>(k), in.count, t);
    }
  }
  if (!scene_) return;
  const auto& ev = scene_->scene().script().events;
  while (next_scene_event_ < ev.size() && ev[next_scene_event_].t_s <= t + 1e-9) {
    const io::SceneEvent& e = ev[next_scene_event_++];
    apply_scene_event(e.kind, e.count, t);
  }
}

void FeedingRun::apply_scene_event(io::SceneEventKind kind, int count, double t) {
  {
    log({{"t", t},
         {"type", "scene_event"},
         {"kind", std::string(io::to_string(kind))},
         {"count", count}});
    switch (kind) {
      case io::SceneEventKind::estop:
        pending_ = control::Command::estop;
        estop_s_ = t;
        break;
      case io::SceneEventKind::release:
        pending_ = control::Command::release;
        break;
      case io::SceneEventKind::servo_silence:
      case io::SceneEventKind::servo_garbage:
        if (board_) {
          servo::SimFault f;
          f.kind = kind == io::SceneEventKind::servo_silence ? servo::SimFaultKind::kSilence
                                                             : servo::SimFaultKind::kGarbage;
          f.count = count;
          board_->inject(f);
        }
        break;
      default:
        break;  // camera events are the source's
    }
  }
}

bool FeedingRun::finished(double t) {
  if (!ending_) {
    const bool stop = opt_.stop && opt_.stop->load();
    const bool timeout = opt_.max_duration_s > 0 && t >= opt_.max_duration_s;
    if (stop || timeout) {
      ending_ = true;
      end_deadline_ = t + 15.0;
      pending_ = control::Command::go_home;
      log({{"t", t}, {"type", "ending"}, {"why", stop ? "signal" : "duration"}});
    }
    return false;
  }
  const State s = controller_->state();
  if (s == State::stopped) return true;
  if (s == State::home && (exec_->status().arrived || exec_->status().refused)) return true;
  return t > end_deadline_;
}

void FeedingRun::loop_sim() {
  const double tick_period = 1.0 / c_.motion.limits.rate_hz;
  double next_tick = 0.0;
  io::StereoFrame f;
  update_spoon();
  bool have = source_->next(f);
  for (;;) {
    if (!have && !ending_) {
      ending_ = true;
      end_deadline_ = t_ + 15.0;
      pending_ = control::Command::go_home;
    }
    if (finished(t_)) break;
    const double next_frame = have ? f.t_s : 1e300;
    const bool is_tick = next_tick <= next_frame;
    t_ = is_tick ? next_tick : next_frame;
    sim_t_.store(t_);
    if (c_.realtime) {
      const double ahead = wall_start_ + t_ - wall_s();
      if (ahead > 0) std::this_thread::sleep_for(std::chrono::duration<double>(ahead));
    }
    apply_scene_events(t_);
    if (is_tick) {
      tick(t_);
      next_tick += tick_period;
    } else {
      handle_frame(f, t_);
      update_spoon();
      have = source_->next(f);
    }
    status_line(t_);
    sample_memory(t_);
  }
}

void FeedingRun::loop_live() {
  const double tick_period = 1.0 / c_.motion.limits.rate_hz;
  LiveFeed feed(*source_);
  double next_tick = 0.0;
  io::StereoFrame f;
  for (;;) {
    t_ = wall_s() - wall_start_;
    if (finished(t_)) break;
    if (t_ >= next_tick) {
      tick(t_);
      next_tick += tick_period;
      if (next_tick < t_) next_tick = t_ + tick_period;  // fell behind: skip, do not burst
      continue;
    }
    if (feed.take(f, wall_start_ + next_tick)) {
      f.t_s -= wall_start_;
      t_ = wall_s() - wall_start_;
      handle_frame(f, f.t_s);
      feed.done_processing();
    }
    status_line(t_);
    sample_memory(t_);
  }
  frames_dropped_ += feed.dropped();
}

void FeedingRun::annotate(const io::StereoFrame& f, const control::PairObservation& po,
                          const vision::DetectionResult& dl, const vision::DetectionResult& dr) {
  cv::Mat canvas(f.left.rows, f.left.cols * 2, CV_8UC3);
  f.left.copyTo(canvas(cv::Rect(0, 0, f.left.cols, f.left.rows)));
  f.right.copyTo(canvas(cv::Rect(f.left.cols, 0, f.right.cols, f.right.rows)));
  const vision::DetectionResult* views[2] = {&dl, &dr};
  for (int v = 0; v < 2; ++v) {
    const vision::DetectionResult& r = *views[v];
    const int dx = v * f.left.cols;
    if (!r.shape_found) continue;
    for (std::size_t k = 0; k < r.shape.size(); ++k) {
      const cv::Scalar c = k >= 48                ? cv::Scalar(0, 0, 255)
                           : (k >= 31 && k <= 35) ? cv::Scalar(255, 0, 255)
                                                  : cv::Scalar(0, 255, 0);
      // The nearest pixel (the points are in the image frame: pixel centres at integers).
      cv::circle(canvas,
                 {static_cast<int>(std::lround(r.shape[k].x)) + dx,
                  static_cast<int>(std::lround(r.shape[k].y))},
                 2, c, cv::FILLED);
    }
  }
  const std::string state(control::to_string(controller_->state()));
  const cv::Scalar colour =
      controller_->state() == State::stopped ? cv::Scalar(0, 0, 255) : cv::Scalar(40, 220, 40);
  cv::putText(canvas, state + "  bites " + std::to_string(controller_->bites_completed()), {10, 24},
              cv::FONT_HERSHEY_SIMPLEX, 0.7, colour, 2);
  char line[160];
  std::snprintf(line, sizeof line, "t %.2f s  mouth (%.0f, %.0f, %.0f) mm  opening %.2f  %s", f.t_s,
                po.obs.mouth_cam_mm.x_mm, po.obs.mouth_cam_mm.y_mm, po.obs.mouth_cam_mm.z_mm,
                std::isfinite(po.obs.opening) ? po.obs.opening : -1.0,
                std::string(control::to_string(po.verdict)).c_str());
  cv::putText(canvas, line, {10, f.left.rows - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {255, 255, 255},
              1);
  if (po.obs.mouth_valid) {
    const stereo::StereoProjection pr = model_->project(po.mouth_raw_mm);
    if (pr.visible) {
      cv::circle(canvas, {static_cast<int>(pr.left.x_px), static_cast<int>(pr.left.y_px)}, 6,
                 {0, 255, 255}, 2);
      cv::circle(canvas,
                 {static_cast<int>(pr.right.x_px) + f.left.cols, static_cast<int>(pr.right.y_px)},
                 6, {0, 255, 255}, 2);
    }
  }
  video_->push(std::move(canvas));
}

// Memory every 5 s of run time (and at the end): private dirty (heap, frames, models) and
// resident, for the summary's curve.
void FeedingRun::sample_memory(double t, bool force) {
  if (!force && t < next_memory_t_) return;
  next_memory_t_ = t + 5.0;
  const auto [priv, rss] = memory_kb();
  if (memory_.size() < 100000) memory_.push_back({t, priv, rss});
}

void FeedingRun::status_line(double t, bool final_line) {
  if (!tty_ || !opt_.status_line) return;
  const double now = wall_s();
  if (!final_line && now - last_status_wall_ < 0.25) return;
  last_status_wall_ = now;
  const auto& m = last_obs_.obs.mouth_cam_mm;
  const double fps = frames_processed_ / std::max(1e-3, t);
  const double lat = last_times_.total_ms;
  std::fprintf(stderr,
               "\r[%6.1f s] %-11s bites %d  fps %4.1f  dropped %d  mouth (%4.0f,%4.0f,%4.0f) mm  "
               "open %.2f  latency %.2f ms ",
               t, std::string(control::to_string(controller_->state())).c_str(),
               controller_->bites_completed(), fps, frames_dropped_, m.x_mm, m.y_mm, m.z_mm,
               std::isfinite(last_obs_.obs.opening) ? last_obs_.obs.opening : 0.0, lat);
  if (final_line) std::fputc('\n', stderr);
}

json FeedingRun::bites_json() const {
  json bites = json::array();
  for (const BiteRecord& b : bites_) {
    auto known = [](bool ok, double v) { return ok ? json(v) : json(nullptr); };
    bites.push_back(
        {{"number", b.number},
         {"completed", b.done},
         {"standoff_error_mm", known(b.standoff_error_mm >= 0, b.standoff_error_mm)},
         {"standoff_error_xy_mm", {b.standoff_dx_mm, b.standoff_dy_mm}},
         {"standoff_height_mm", b.standoff_height_mm},
         {"entry_error_mm", known(b.entry_error_mm >= 0, b.entry_error_mm)},
         {"entry_error_xy_mm",
          b.entry_error_mm >= 0 ? json{b.deepest_x_err_mm, b.deepest_y_mm - b.deepest_expected_y_mm}
                                : json(nullptr)},
         {"open_reaction_ms", known(b.approach_cmd_s >= 0 && b.open_truth_s >= 0,
                                    (b.approach_cmd_s - b.open_truth_s) * 1e3)},
         {"close_reaction_ms", known(b.withdraw_cmd_s >= 0 && b.close_truth_s >= 0,
                                     (b.withdraw_cmd_s - b.close_truth_s) * 1e3)}});
  }
  return bites;
}

json FeedingRun::safety_json() const {
  json safety = json::array();
  for (const SafetyRecord& s : safety_) {
    safety.push_back(
        {{"t_s", s.t_s},
         {"frame", s.frame},
         {"trigger", std::string(control::to_string(s.trigger))},
         {"from", std::string(control::to_string(s.from))},
         {"to", std::string(control::to_string(s.to))},
         {"outcome", std::string(control::to_string(s.outcome))},
         {"shown_s", s.shown_s},
         {"response_s", s.response_s},
         {"repeats", s.repeats},
         {"reaction_ms", s.response_s >= 0 ? (s.response_s - s.shown_s) * 1e3 : -1.0}});
  }
  return safety;
}

json FeedingRun::stage_times_json() const {
  json stages;
  auto pct = [](const TimeHistogram& h) {
    return json{{"p50", h.percentile(0.5)},
                {"p90", h.percentile(0.9)},
                {"p99", h.percentile(0.99)},
                {"max", h.max()}};
  };
  const char* names[] = {"detect_left_ms", "detect_right_ms", "observe_ms", "control_ms",
                         "frame_to_command_ms"};
  for (std::size_t k = 0; k < stage_hist_.size(); ++k) stages[names[k]] = pct(stage_hist_[k]);
  return stages;
}

json FeedingRun::servo_json() {
  json servo = {{"port", port_->name()},
                {"simulated", board_ != nullptr},
                {"commands", commands_sent_},
                {"failed_commands", command_faults_},
                {"outside_limits_sent", outside_limits_}};
  if (board_) {
    const int outside = board_outside_.load();
    servo["board_frames_received"] = board_->frames_received();
    servo["board_positions_outside_limits"] = outside;
    outside_limits_ += outside;
  }
  return servo;
}

json FeedingRun::summary_json(double t_end) {
  json j;
  j["source"] = source_->describe();
  j["servo"] = port_->name() + (board_ ? " (simulated board)" : "");
  j["detector"] = {{"preset", c_.preset},
                   {"model", c_.detector_model.empty() ? "built-in" : c_.detector_model},
                   {"lip_start", c_.detector_lip_start}};
  j["duration_s"] = t_end;
  j["bites_completed"] = controller_->bites_completed();
  j["final_state"] = std::string(control::to_string(controller_->state()));
  j["baseline"] = {{"learned", controller_->baseline().learned},
                   {"closed", controller_->baseline().closed},
                   {"open", controller_->baseline().open},
                   {"open_on", controller_->baseline().open_on},
                   {"open_off", controller_->baseline().open_off}};
  j["bites"] = bites_json();
  j["safety_events"] = safety_json();
  j["targets_refused"] = refusals_;
  j["frames"] = {{"seen", frames_seen_},
                 {"processed", frames_processed_},
                 {"dropped_busy", frames_dropped_},
                 {"lost_by_source", frames_without_pair_}};
  j["stage_times"] = stage_times_json();
  j["servo"] = servo_json();
  if (video_)
    j["video"] = {{"path", video_->path()},
                  {"frames_written", video_->written()},
                  {"frames_dropped", video_->dropped()}};
  j["event_log"] = events_path_;
  if (!events_.good())
    j["event_log_error"] =
        events_path_ + ": not all of it was written (disk full or file too large)";
  if (recorder_) {
    const io::RecordingStatus rs = recorder_->status();
    j["recording"] = {{"dir", recorder_->dir()},
                      {"pairs_pushed", rs.pushed},
                      {"pairs_written", rs.written},
                      {"pairs_dropped", rs.dropped},
                      {"write_errors", rs.write_errors},
                      {"first_error", rs.first_error},
                      {"png_bytes", rs.bytes}};
  }
  if (replay_) {
    const io::RecordingInfo& ri = replay_->info();
    j["replay"] = {{"recording", ri.dir},
                   {"recorded_source", ri.source},
                   {"recorded_live", ri.live},
                   {"pairs_indexed", replay_->pairs()},
                   {"complete", replay_->end_note().empty()},
                   {"stopped", replay_->end_note()},
                   {"inputs_fed", next_input_}};
  }
  json mem = json::array();
  for (const MemorySample& m : memory_)
    mem.push_back({{"t_s", m.t_s}, {"private_dirty_kb", m.private_dirty_kb}, {"rss_kb", m.rss_kb}});
  j["memory"] = mem;
  return j;
}

RunResult FeedingRun::run() {
  tty_ = ::isatty(2) != 0;
  wall_start_ = wall_s();
  home_first();
  if (c_.auto_start) pending_ = control::Command::start;
  if (source_->live())
    loop_live();
  else
    loop_sim();
  status_line(t_, true);
  sample_memory(t_, true);
  if (opt_.view) opt_.view->on_end();
  if (recorder_) {
    poll_recording(t_);
    const io::RecordingStatus rs = recorder_->finish();
    if (rs.write_errors > 0)
      std::fprintf(stderr,
                   "mealassist run: recording %s: %d pairs lost to write errors (first: %s)\n",
                   recorder_->dir().c_str(), rs.write_errors, rs.first_error.c_str());
  }
  if (replay_ && !replay_->end_note().empty())
    std::fprintf(stderr, "mealassist replay: the recording is cut off: %s\n",
                 replay_->end_note().c_str());
  events_.flush();
  json s = summary_json(t_);
  RunResult r;
  r.summary_path = opt_.summary_path.empty() ? (fs::path(c_.out_dir) / "summary.json").string()
                                             : opt_.summary_path;
  std::ofstream out(r.summary_path);
  if (!out) throw IoError(r.summary_path + ": cannot be written");
  out << s.dump(2) << '\n';
  r.bites = controller_->bites_completed();
  r.safety_events = static_cast<int>(safety_.size());
  r.commands_outside_limits = outside_limits_;
  r.ended_stopped = controller_->state() == State::stopped;
  if (replay_) r.replay_note = replay_->end_note();
  if (recorder_) {
    r.record_write_errors = recorder_->status().write_errors;
    r.record_dropped = recorder_->status().dropped;
  }
  if (report_) {
    write_report(s);
    r.report_path = opt_.report_path;
  }
  std::printf(
      "mealassist %s: %s, %d bites in %.1f s, %d safety events, %d frames processed, %d dropped; "
      "summary %s\n",
      replay_ ? "replay" : "run", source_->describe().c_str(), r.bites, t_, r.safety_events,
      frames_processed_, frames_dropped_, r.summary_path.c_str());
  return r;
}

void FeedingRun::write_report(const json& summary) {
  ReportData& r = *report_;
  r.title = (replay_ ? "replay of " : "run: ") + source_->describe();
  r.source = source_->describe();
  {
    const std::time_t now = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&now, &tm);
    char b[32];
    std::strftime(b, sizeof b, "%Y-%m-%d %H:%M:%S UTC", &tm);
    r.generated_utc = b;
  }
  r.duration_s = t_;
  r.bites = controller_->bites_completed();
  r.final_state = std::string(control::to_string(controller_->state()));
  r.frames_processed = frames_processed_;
  r.frames_dropped = frames_dropped_;
  const TimeHistogram& lat = stage_hist_[4];
  r.latency_p50_ms = lat.percentile(0.5);
  r.latency_p90_ms = lat.percentile(0.9);
  r.latency_p99_ms = lat.percentile(0.99);
  r.latency_max_ms = lat.max();
  if (replay_ && !replay_->end_note().empty())
    r.notes.push_back("The recording is cut off: " + replay_->end_note() + ".");
  if (replay_ && replay_->info().live)
    r.notes.push_back(
        "Recorded from cameras on the wall clock: the detections on each pair are those of the "
        "run; the "
        "controller's decisions are recomputed on the recorded timestamps with the simulated "
        "board.");
  if (summary.contains("recording") && summary["recording"]["write_errors"].get<int>() > 0)
    r.notes.push_back(
        "Recording: " + std::to_string(summary["recording"]["write_errors"].get<int>()) +
        " pairs lost to write errors (first: " +
        summary["recording"]["first_error"].get<std::string>() + ").");
  const json& se = summary["safety_events"];
  for (std::size_t i = 0; i < r.safety.size() && i < se.size(); ++i) {
    r.safety[i].trigger = se[i]["trigger"].get<std::string>();
    r.safety[i].from = se[i]["from"].get<std::string>();
    r.safety[i].to = se[i]["to"].get<std::string>();
    r.safety[i].outcome = se[i]["outcome"].get<std::string>();
    r.safety[i].reaction_ms = se[i]["reaction_ms"].get<double>();
    r.safety[i].repeats = se[i]["repeats"].get<int>();
  }
  const fs::path path(opt_.report_path);
  std::error_code ec;
  if (path.has_parent_path()) fs::create_directories(path.parent_path(), ec);
  std::ofstream out(path);
  out << report_html(r);
  if (!out.flush()) throw IoError(opt_.report_path + ": the report cannot be written");
}

std::vector<ReplayInput> read_replay_inputs(const std::string& path) {
  std::vector<ReplayInput> out;
  std::ifstream in(path);
  if (!in) return out;
  std::string line;
  while (std::getline(in, line)) {
    if (in.eof() && !line.empty()) break;  // the last line without its newline: cut off
    json j;
    try {
      j = json::parse(line);
      if (!j.is_object() || !j.contains("type") || !j.contains("t")) continue;
      const std::string type = j["type"].get<std::string>();
      ReplayInput r;
      r.t_s = j["t"].get<double>();
      if (type == "scene_event") {
        r.kind = ReplayInput::Kind::scene_event;
        r.name = j["kind"].get<std::string>();
        r.count = j.value("count", 0);
      } else if (type == "command") {
        r.kind = ReplayInput::Kind::command;
        r.name = j["command"].get<std::string>();
      } else if (type == "ending") {
        r.kind = ReplayInput::Kind::end;
        r.name = j.value("why", std::string());
      } else {
        continue;
      }
      out.push_back(r);
    } catch (const json::exception&) {
      break;  // a damaged line: the log ends here
    }
  }
  return out;
}

RunResult run_feeding(const RunOptions& options) {
  FeedingRun run(options);
  return run.run();
}

}  // namespace mealassist::app
