#include "mealassist/web/dashboard.hpp"

#include <httplib.h>
#include <sys/resource.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <deque>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>
#include <vector>

#include "mealassist/arm/arm.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/io/calib_file.hpp"
#include "mealassist/stereo/calibration.hpp"
#include "mealassist/stereo/model.hpp"

namespace mealassist::web {

using json = nlohmann::json;

namespace {

constexpr int kHistory = 300;     // rolling plots: the last 300 pairs (10 s at 30 fps)
constexpr int kEventsKept = 200;  // timeline entries handed to the server
constexpr int kEventsPerReply = 80;

double wall_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

struct Sample {
  double t_s = 0.0;
  bool valid = false;
  double x = 0.0, y = 0.0, z = 0.0, opening = 0.0;
};

// One processed pair as the server sees it. Written only by the loop (the slot it owns),
// read only by the server (the slot it owns); the third slot is the latest published one.
struct Slot {
  bool have = false;
  double t_s = 0.0;
  std::int64_t frame = -1;
  cv::Mat left, right;
  std::array<bool, 2> shape_found{};
  std::array<std::array<vision::PointF, 68>, 2> shape{};
  control::PairObservation po;
  control::State state = control::State::home;
  int bites = 0;
  arm::JointAngles commanded;
  arm::ServoCounts counts;
  bool sim_board = false;
  double fps = 0.0;
  int dropped = 0;
  double latency_ms = 0.0;
  std::array<Sample, kHistory> history{};
  int history_n = 0;
  std::vector<std::string> events;  // the newest kEventsKept timeline lines (JSON)
  std::int64_t events_total = 0;    // sequence number of the last one
};

const char* kSettingKeys[] = {"approach_speed_mm_s", "entry_speed_mm_s", "standoff_mm", "pause_s"};

}  // namespace

std::optional<control::Command> command_from_string(std::string_view name) {
  using control::Command;
  for (Command c : {Command::start, Command::pause, Command::bite_now, Command::go_home,
                    Command::estop, Command::release})
    if (control::to_string(c) == name) return c;
  return std::nullopt;
}

struct Dashboard::Impl {
  DashboardOptions opt;
  arm::Arm arm;
  std::unique_ptr<stereo::StereoModel> model;
  double fx_px = 500.0;
  json config_json;
  httplib::Server server;
  std::thread listener;
  std::atomic<bool> listen_done{false};
  int port = 0;

  // ---- frames: triple buffer, the loop never waits ----
  std::array<Slot, 3> slots;
  static constexpr unsigned kFresh = 4;
  std::atomic<unsigned> latest{1};  // index of the latest published slot (| kFresh when unread)
  unsigned write_index = 0;         // the loop's
  std::atomic<long> received{0}, taken{0};
  std::atomic<bool> ended{false};
  // loop-owned rolling state
  std::array<Sample, kHistory> history{};
  int history_head = 0, history_n = 0;
  std::deque<std::string> events;
  std::int64_t events_total = 0;
  double last_t_s = 0.0;

  // ---- the server's side of the frames (read_mutex: server threads only) ----
  std::mutex read_mutex;
  unsigned read_index = 2;
  std::int64_t state_frame = -2;
  json state_cache;
  struct Jpeg {
    std::int64_t frame = -2;
    double wall = -1e9;
    std::string bytes;
  };
  std::array<Jpeg, 2> jpeg;

  // ---- commands: a queue (server threads push under cmd_mutex; the loop only try_locks),
  // an emergency stop also flagged so that it gets through while a server thread holds the lock.
  std::mutex cmd_mutex;
  std::deque<std::pair<control::Command, std::uint64_t>> cmds;
  std::uint64_t cmd_issued = 0;             // under cmd_mutex
  std::atomic<std::uint64_t> cmd_taken{0};  // every command up to this one was taken
  std::atomic<bool> estop_pending{false};
  std::atomic<std::uint64_t> estop_seq{0};  // the newest emergency stop's number
  std::uint64_t estop_bypassed = 0;         // the loop's: taken through the flag
  std::atomic<double> last_take_wall{0.0};

  // ---- settings: one pending change, its outcome ----
  std::mutex settings_mutex;
  std::optional<app::SettingsChange> settings_pending;  // under settings_mutex
  std::uint64_t settings_issued = 0;                    // under settings_mutex
  std::uint64_t settings_done = 0;                      // under settings_mutex
  bool settings_applied = false;
  std::string settings_message;
  control::ControllerConfig current;  // under settings_mutex: values in force
  // the loop's side: the change it took and an outcome not yet handed over
  std::optional<app::SettingsChange> loop_change;
  std::uint64_t loop_change_seq = 0;
  std::optional<std::pair<bool, std::string>> loop_result;

  explicit Impl(DashboardOptions o) : opt(std::move(o)), arm(opt.config.arm) {
    const app::RunConfig& c = opt.config;
    stereo::StereoCalibration calib =
        c.calib_file.empty() ? stereo::thesis_hardware() : io::read_calibration(c.calib_file);
    if (!c.calib_file.empty() && calib.angle.width_px == 0)
      calib.angle = stereo::fit_angle_model(calib);
    const auto kind = stereo::model_kind_from_string(c.model);
    if (!kind) throw ConfigError("calibration.model '" + c.model + "' is not a stereo model");
    model = stereo::make_model(*kind, calib);
    fx_px = calib.left.fx_px;
    current = c.controller;
    json cfg = json::array();
    for (const app::ConfigKey& k : app::config_values(c))
      cfg.push_back({{"key", k.key},
                     {"value", k.default_text},
                     {"unit", k.unit},
                     {"range", k.range},
                     {"doc", k.doc}});
    config_json = std::move(cfg);
    if (opt.token.empty()) opt.token = random_token();
    check_token(opt.token);
    for (Slot& s : slots) s.events.reserve(kEventsKept);
  }

  // ---------------- the loop's side ----------------
  void add_event(json j) {
    events.push_back(j.dump());
    ++events_total;
    if (events.size() > static_cast<std::size_t>(kEventsKept)) events.pop_front();
  }

  void on_frame(const app::RunSnapshot& s) {
    received.fetch_add(1, std::memory_order_relaxed);
    last_t_s = s.t_s;
    for (const std::string& e : s.new_events) {
      events.push_back(e);
      ++events_total;
      if (events.size() > static_cast<std::size_t>(kEventsKept)) events.pop_front();
    }
    const control::Observation& o = s.observation.obs;
    history[static_cast<std::size_t>(history_head)] = {s.t_s,
                                                       o.mouth_valid,
                                                       o.mouth_cam_mm.x_mm,
                                                       o.mouth_cam_mm.y_mm,
                                                       o.mouth_cam_mm.z_mm,
                                                       std::isfinite(o.opening) ? o.opening : -1.0};
    history_head = (history_head + 1) % kHistory;
    history_n = std::min(history_n + 1, kHistory);

    Slot& w = slots[write_index];
    w.have = true;
    w.t_s = s.t_s;
    w.frame = s.frame;
    s.left.copyTo(w.left);  // reuses the slot's buffers: no allocation after the first frames
    s.right.copyTo(w.right);
    w.shape_found = s.shape_found;
    w.shape = s.shape;
    w.po = s.observation;
    w.state = s.state;
    w.bites = s.bites;
    w.commanded = s.commanded;
    w.counts = s.counts;
    w.sim_board = s.sim_board;
    w.fps = s.fps;
    w.dropped = s.dropped;
    w.latency_ms = s.latency_ms;
    const int start = (history_head - history_n + kHistory) % kHistory;
    for (int i = 0; i < history_n; ++i)
      w.history[static_cast<std::size_t>(i)] =
          history[static_cast<std::size_t>((start + i) % kHistory)];
    w.history_n = history_n;
    w.events.resize(events.size());
    for (std::size_t i = 0; i < events.size(); ++i) w.events[i] = events[i];
    w.events_total = events_total;
    const unsigned prev = latest.exchange(write_index | kFresh, std::memory_order_acq_rel);
    write_index = prev & 3u;
  }

  std::optional<control::Command> take_command() {
    flush_settings_result();
    last_take_wall.store(wall_s(), std::memory_order_relaxed);
    std::unique_lock<std::mutex> lk(cmd_mutex, std::try_to_lock);
    if (!lk.owns_lock()) {
      // a server thread holds the queue for a moment: an emergency stop still goes through
      if (estop_pending.exchange(false)) {
        estop_bypassed = estop_seq.load();
        note_taken(estop_bypassed);
        return took(control::Command::estop);
      }
      return std::nullopt;
    }
    while (!cmds.empty()) {
      const auto [c, seq] = cmds.front();
      cmds.pop_front();
      if (c == control::Command::estop) {
        estop_pending.store(false);
        if (seq <= estop_bypassed) {  // already taken through the flag
          note_taken(seq);
          continue;
        }
      }
      note_taken(seq);
      return took(c);
    }
    return std::nullopt;
  }

  void note_taken(std::uint64_t seq) {
    std::uint64_t cur = cmd_taken.load();
    while (cur < seq && !cmd_taken.compare_exchange_weak(cur, seq)) {
    }
  }

  control::Command took(control::Command c) {
    add_event({{"t", last_t_s},
               {"type", "command"},
               {"command", std::string(control::to_string(c))},
               {"from", "view"}});
    return c;
  }

  std::optional<app::SettingsChange> take_settings() {
    if (loop_change) return std::nullopt;  // the previous one's outcome is not handed over yet
    std::unique_lock<std::mutex> lk(settings_mutex, std::try_to_lock);
    if (!lk.owns_lock() || !settings_pending) return std::nullopt;
    loop_change = std::exchange(settings_pending, std::nullopt);
    loop_change_seq = settings_issued;
    return loop_change;
  }

  void settings_result(bool applied, const std::string& message) {
    loop_result = {applied, message};
    json e{{"t", last_t_s}, {"type", "settings"}, {"applied", applied}};
    if (!applied) e["why"] = message;
    add_event(std::move(e));
    flush_settings_result();
  }

  void flush_settings_result() {
    if (!loop_result) return;
    std::unique_lock<std::mutex> lk(settings_mutex, std::try_to_lock);
    if (!lk.owns_lock()) return;  // handed over at the next tick
    settings_applied = loop_result->first;
    settings_message = loop_result->second;
    settings_done = loop_change_seq;
    if (settings_applied && loop_change) {
      if (loop_change->approach_speed_mm_s)
        current.approach_speed_mm_s = *loop_change->approach_speed_mm_s;
      if (loop_change->entry_speed_mm_s) current.entry_speed_mm_s = *loop_change->entry_speed_mm_s;
      if (loop_change->standoff_mm) current.standoff_mm = *loop_change->standoff_mm;
      if (loop_change->pause_s) current.pause_s = *loop_change->pause_s;
    }
    loop_result.reset();
    loop_change.reset();
  }

  // ---------------- the server's side ----------------
  // Takes the newest published slot, if there is one (read_mutex held).
  Slot& current_slot() {
    if (latest.load(std::memory_order_acquire) & kFresh) {
      const unsigned prev = latest.exchange(read_index, std::memory_order_acq_rel);
      read_index = prev & 3u;
      taken.fetch_add(1, std::memory_order_relaxed);
    }
    return slots[read_index];
  }

  std::uint64_t post(control::Command c) {
    std::lock_guard<std::mutex> lk(cmd_mutex);
    const std::uint64_t seq = ++cmd_issued;
    if (c == control::Command::estop) {
      cmds.clear();  // what was asked before the stop is moot
      cmds.emplace_front(c, seq);
      estop_seq.store(seq);
      estop_pending.store(true);
    } else {
      if (cmds.size() >= 32) cmds.pop_front();
      cmds.emplace_back(c, seq);
    }
    return seq;
  }

  json state_json(std::int64_t since) {
    std::lock_guard<std::mutex> lk(read_mutex);
    Slot& s = current_slot();
    if (s.frame != state_frame || !s.have) {
      state_frame = s.frame;
      state_cache = build_state(s);
    }
    json j = state_cache;
    json ev = json::array();
    const std::int64_t first_seq = s.events_total - static_cast<std::int64_t>(s.events.size()) + 1;
    std::int64_t from = std::max<std::int64_t>(since + 1, s.events_total - kEventsPerReply + 1);
    from = std::max(from, first_seq);
    for (std::int64_t q = from; q <= s.events_total; ++q) {
      json e = json::parse(s.events[static_cast<std::size_t>(q - first_seq)], nullptr, false);
      if (e.is_discarded()) continue;
      e["seq"] = q;
      ev.push_back(std::move(e));
    }
    j["events"] = std::move(ev);
    j["events_total"] = s.events_total;
    return j;
  }

  json build_state(const Slot& s) {
    json j;
    j["have_frame"] = s.have;
    j["t_s"] = s.t_s;
    j["frame"] = s.frame;
    j["state"] = std::string(control::to_string(s.state));
    j["bites"] = s.bites;
    const control::PairObservation& po = s.po;
    j["verdict"] = std::string(control::to_string(po.verdict));
    j["face"] = po.obs.face;
    j["head_down"] = po.obs.head_down;
    const CameraPointMm& m = po.obs.mouth_cam_mm;
    json mouth{{"valid", po.obs.mouth_valid}, {"x_mm", m.x_mm}, {"y_mm", m.y_mm}, {"z_mm", m.z_mm}};
    const arm::ArmPointMm ma = arm.config().camera_to_arm.apply(m);
    mouth["arm_mm"] = {ma.x_mm, ma.y_mm, ma.z_mm};
    j["mouth"] = mouth;
    j["opening"] = number_or_null(po.obs.opening);
    j["opening_raw"] = number_or_null(po.opening_raw);
    j["lip_gap_mm"] = number_or_null(po.lip_gap_mm);
    j["epipolar_px"] = po.epipolar_px;
    j["match_score"] = po.match_score;
    j["pitch_deg"] = po.pitch_deg;
    const arm::ArmPose p = arm.forward(s.commanded);
    const auto& links = arm.config().links;
    json theta = json::array(), counts = json::array();
    for (int k = 0; k < arm::kJointCount; ++k) {
      theta.push_back(s.commanded[k] * 180.0 / arm::kPi);
      counts.push_back(s.counts[k]);
    }
    j["arm"] = {
        {"theta_deg", theta},
        {"counts", counts},
        {"links_mm", {links.l1_mm, links.l2_mm, links.l3_mm}},
        {"elbow_mm", {p.elbow.x_mm, p.elbow.y_mm}},
        {"wrist_mm", {p.wrist.x_mm, p.wrist.y_mm}},
        {"tip_mm", {p.tip.x_mm, p.tip.y_mm}},
        {"home_tip_mm", {opt.config.motion.home_tip_mm.x_mm, opt.config.motion.home_tip_mm.y_mm}}};
    j["sim_board"] = s.sim_board;
    j["fps"] = s.fps;
    j["dropped"] = s.dropped;
    j["latency_ms"] = s.latency_ms;
    json ht = json::array(), hx = json::array(), hy = json::array(), hz = json::array(),
         ho = json::array();
    for (int i = 0; i < s.history_n; ++i) {
      const Sample& h = s.history[static_cast<std::size_t>(i)];
      ht.push_back(std::round(h.t_s * 1000.0) / 1000.0);
      hx.push_back(h.valid ? json(std::round(h.x * 10.0) / 10.0) : json(nullptr));
      hy.push_back(h.valid ? json(std::round(h.y * 10.0) / 10.0) : json(nullptr));
      hz.push_back(h.valid ? json(std::round(h.z * 10.0) / 10.0) : json(nullptr));
      ho.push_back(h.opening >= 0 ? json(std::round(h.opening * 1000.0) / 1000.0) : json(nullptr));
    }
    j["history"] = {{"t_s", ht}, {"x_mm", hx}, {"y_mm", hy}, {"z_mm", hz}, {"opening", ho}};
    return j;
  }

  json settings_json() {
    std::lock_guard<std::mutex> lk(settings_mutex);
    json j{{"approach_speed_mm_s", current.approach_speed_mm_s},
           {"entry_speed_mm_s", current.entry_speed_mm_s},
           {"standoff_mm", current.standoff_mm},
           {"pause_s", current.pause_s}};
    return j;
  }

  // The annotated view: face points, nostrils, mouth, the measured mouth, the spoon.
  std::pair<std::string, std::int64_t> jpeg_of(int v) {
    std::lock_guard<std::mutex> lk(read_mutex);
    Slot& s = current_slot();
    Jpeg& cache = jpeg[static_cast<std::size_t>(v)];
    const double now = wall_s();
    if (!s.have) return {};
    if (cache.frame == s.frame ||
        (now - cache.wall < opt.min_encode_interval_s && !cache.bytes.empty()))
      return {cache.bytes, cache.frame};
    cv::Mat img = (v == 0 ? s.left : s.right).clone();
    draw(img, s, v);
    std::vector<uchar> buf;
    cv::imencode(".jpg", img, buf, {cv::IMWRITE_JPEG_QUALITY, opt.jpeg_quality});
    cache.bytes.assign(buf.begin(), buf.end());
    cache.frame = s.frame;
    cache.wall = now;
    return {cache.bytes, cache.frame};
  }

  void draw(cv::Mat& img, const Slot& s, int v) {
    const auto pt = [](double x, double y) {
      return cv::Point(static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y)));
    };
    const auto proj = [&](const CameraPointMm& p) -> std::optional<cv::Point> {
      const stereo::StereoProjection pr = model->project(p);
      if (!pr.visible) return std::nullopt;
      const stereo::PixelPoint& q = v == 0 ? pr.left : pr.right;
      if (!std::isfinite(q.x_px) || !std::isfinite(q.y_px) || std::abs(q.x_px) > 1e5 ||
          std::abs(q.y_px) > 1e5)
        return std::nullopt;
      return pt(q.x_px, q.y_px);
    };
    // the spoon and the arm where they were last commanded
    const arm::ArmPose p = arm.forward(s.commanded);
    const auto cam = [&](const arm::PlanarPointMm& a) {
      return arm.config().camera_to_arm.inverse(arm::ArmPointMm{a.x_mm, a.y_mm, 0.0});
    };
    const arm::PlanarPointMm joints[] = {{0, 0}, p.elbow, p.wrist, p.tip};
    std::optional<cv::Point> prev;
    for (int k = 0; k < 4; ++k) {
      const auto q = proj(cam(joints[k]));
      if (q && prev)
        cv::line(img, *prev, *q, k == 3 ? cv::Scalar(255, 255, 0) : cv::Scalar(255, 160, 0),
                 k == 3 ? 2 : 3, cv::LINE_AA);
      prev = q;
    }
    if (prev) {
      const double z = std::max(50.0, cam(p.tip).z_mm);
      cv::circle(img, *prev, std::max(3, static_cast<int>(fx_px * 11.0 / z)), {255, 255, 0}, 2,
                 cv::LINE_AA);
    }
    if (s.shape_found[static_cast<std::size_t>(v)]) {
      const auto& sh = s.shape[static_cast<std::size_t>(v)];
      for (std::size_t k = 0; k < sh.size(); ++k) {
        const cv::Scalar c = k >= 48                ? cv::Scalar(0, 0, 255)
                             : (k >= 31 && k <= 35) ? cv::Scalar(255, 0, 255)
                                                    : cv::Scalar(0, 255, 0);
        cv::circle(img, pt(sh[k].x, sh[k].y), k >= 31 && k <= 35 ? 3 : 2, c, cv::FILLED,
                   cv::LINE_AA);
      }
    }
    if (s.po.obs.mouth_valid) {
      const CameraPointMm& m = s.po.obs.mouth_cam_mm;
      if (const auto q = proj(m)) cv::circle(img, *q, 7, {0, 255, 255}, 2, cv::LINE_AA);
    }
    cv::putText(img, v == 0 ? "left" : "right", {8, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.6,
                {255, 255, 255}, 2, cv::LINE_AA);
  }

  // The routes (Dashboard's constructor registers them): whether the request carries the
  // control token (else 401), GET /api/state, GET /api/frame/{left,right}.jpg (view v),
  // POST /api/command, POST /api/settings.
  bool authorised(const httplib::Request& req, httplib::Response& res) const;
  void get_state(const httplib::Request& req, httplib::Response& res);
  void get_frame(int v, httplib::Response& res);
  void post_command(const httplib::Request& req, httplib::Response& res);
  void post_settings(const httplib::Request& req, httplib::Response& res);
  // Binds opt.listen (port 0: any free port, in `port`) and serves from the listener thread;
  // DeviceError when the address cannot be bound.
  void listen();
};

namespace {
void send_json(httplib::Response& res, int status, const json& j) {
  res.status = status;
  res.set_content(j.dump(), "application/json");
}

// The server's limits: its thread pool, socket options, timeouts, payload limit and headers.
void configure_server(httplib::Server& s, int threads) {
  s.new_task_queue = [threads] {
    return new httplib::ThreadPool(static_cast<std::size_t>(threads));
  };
  // SO_REUSEADDR (a restart finds the port free at once) but not httplib's default
  // SO_REUSEPORT, with which a second program could bind the same port and share the requests.
  s.set_socket_options([](socket_t sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  s.set_keep_alive_timeout(2);
  s.set_read_timeout(5);
  s.set_write_timeout(5);
  s.set_payload_max_length(8 * 1024);
  s.set_default_headers(
      {{"Cache-Control", "no-store"},
       {"X-Content-Type-Options", "nosniff"},
       {"Referrer-Policy", "no-referrer"},
       {"Content-Security-Policy",
        "default-src 'self'; img-src 'self' blob:; connect-src 'self'; frame-ancestors 'none'"}});
}
}  // namespace

bool Dashboard::Impl::authorised(const httplib::Request& req, httplib::Response& res) const {
  if (bearer_matches(req.get_header_value("Authorization"), opt.token)) return true;
  res.set_header("WWW-Authenticate", "Bearer");
  send_json(res, 401, {{"error", "this needs the control token: Authorization: Bearer TOKEN"}});
  return false;
}

void Dashboard::Impl::get_state(const httplib::Request& req, httplib::Response& res) {
  std::int64_t since = -1;
  if (req.has_param("since")) {
    try {
      since = std::stoll(req.get_param_value("since"));
    } catch (const std::exception&) {
      since = -1;
    }
  }
  json j = state_json(since);
  j["running"] = !ended.load();
  j["settings"] = settings_json();
  j["config"] = config_json;
  j["loop_tick_age_ms"] = (wall_s() - last_take_wall.load()) * 1e3;
  send_json(res, 200, j);
}

void Dashboard::Impl::get_frame(int v, httplib::Response& res) {
  auto [bytes, frame] = jpeg_of(v);
  if (bytes.empty()) {
    res.status = 503;
    res.set_content("no frame yet", "text/plain");
    return;
  }
  res.set_header("X-Frame", std::to_string(frame));
  res.set_content(std::move(bytes), "image/jpeg");
}

void Dashboard::Impl::post_command(const httplib::Request& req, httplib::Response& res) {
  if (!authorised(req, res)) return;
  const json body = json::parse(req.body, nullptr, false);
  if (body.is_discarded() || !body.is_object() || !body.contains("command") ||
      !body["command"].is_string())
    return send_json(res, 400, {{"error", "the body must be {\"command\": NAME}"}});
  const std::string name = body["command"].get<std::string>();
  const auto cmd = command_from_string(name);
  if (!cmd)
    return send_json(res, 400,
                     {{"error", "unknown command '" + name.substr(0, 40) +
                                    "' (start, pause, bite_now, go_home, estop, release)"}});
  if (ended.load()) return send_json(res, 409, {{"error", "the run has ended"}, {"command", name}});
  const double t0 = wall_s();
  const std::uint64_t seq = post(*cmd);
  bool done = false;
  while (!(done = cmd_taken.load() >= seq) && wall_s() - t0 < opt.command_wait_s && !ended.load())
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  send_json(res, done ? 200 : 202,
            {{"command", name}, {"taken", done}, {"wait_ms", (wall_s() - t0) * 1e3}});
}

void Dashboard::Impl::post_settings(const httplib::Request& req, httplib::Response& res) {
  if (!authorised(req, res)) return;
  const json body = json::parse(req.body, nullptr, false);
  if (body.is_discarded() || !body.is_object())
    return send_json(res, 400, {{"error", "the body must be a JSON object"}});
  app::SettingsChange change;
  std::optional<double>* fields[] = {&change.approach_speed_mm_s, &change.entry_speed_mm_s,
                                     &change.standoff_mm, &change.pause_s};
  int n = 0;
  for (auto it = body.begin(); it != body.end(); ++it) {
    int k = 0;
    while (k < 4 && it.key() != kSettingKeys[k]) ++k;
    if (k == 4)
      return send_json(res, 400, {{"error", "unknown setting '" + it.key().substr(0, 40) + "'"}});
    if (!it->is_number() || !std::isfinite(it->get<double>()))
      return send_json(res, 400, {{"error", it.key() + " must be a number"}});
    *fields[k] = it->get<double>();
    ++n;
  }
  if (n == 0) return send_json(res, 400, {{"error", "no setting given"}});
  if (ended.load()) return send_json(res, 409, {{"error", "the run has ended"}});
  std::uint64_t seq;
  {
    std::lock_guard<std::mutex> lk(settings_mutex);
    settings_pending = change;  // a newer change replaces one not yet taken
    seq = ++settings_issued;
  }
  const double t0 = wall_s();
  for (;;) {
    {
      std::lock_guard<std::mutex> lk(settings_mutex);
      if (settings_done >= seq)
        return send_json(res, settings_applied ? 200 : 422,
                         {{"applied", settings_applied},
                          {"message", settings_message},
                          {"settings",
                           {{"approach_speed_mm_s", current.approach_speed_mm_s},
                            {"entry_speed_mm_s", current.entry_speed_mm_s},
                            {"standoff_mm", current.standoff_mm},
                            {"pause_s", current.pause_s}}}});
    }
    if (wall_s() - t0 > 2.0 || ended.load())
      return send_json(res, 504, {{"error", "the loop did not answer"}});
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

void Dashboard::Impl::listen() {
  const ListenAddress& a = opt.listen;
  if (a.port == 0) {
    port = server.bind_to_any_port(a.host);
    if (port <= 0) throw DeviceError("dashboard: cannot listen on " + a.host + " (any port)");
  } else {
    if (!server.bind_to_port(a.host, a.port))
      throw DeviceError(
          "dashboard: cannot listen on " + a.host + ":" + std::to_string(a.port) +
          " (in use, or not an address of this machine); choose another with --ui ADDR:PORT");
    port = a.port;
  }
  listener = std::thread([this] {
    // The server's threads (created from this one) yield to the control loop.
    setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), 10);
    server.listen_after_bind();
    listen_done.store(true);
  });
}

Dashboard::Dashboard(DashboardOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {
  Impl& m = *impl_;
  httplib::Server& s = m.server;
  configure_server(s, std::max(2, m.opt.threads));
  s.Get("/api/state",
        [&m](const httplib::Request& req, httplib::Response& res) { m.get_state(req, res); });
  for (int v = 0; v < 2; ++v)
    s.Get(v == 0 ? "/api/frame/left.jpg" : "/api/frame/right.jpg",
          [&m, v](const httplib::Request&, httplib::Response& res) { m.get_frame(v, res); });
  s.Post("/api/command",
         [&m](const httplib::Request& req, httplib::Response& res) { m.post_command(req, res); });
  s.Post("/api/settings",
         [&m](const httplib::Request& req, httplib::Response& res) { m.post_settings(req, res); });
  // The page and its files, from the binary only; any other path is 404.
  s.Get(R"(/.*)", [](const httplib::Request& req, httplib::Response& res) {
    const Asset* a = find_asset(req.path);
    if (!a) {
      res.status = 404;
      res.set_content("not found\n", "text/plain");
      return;
    }
    res.set_content(std::string(a->body), std::string(a->content_type));
  });
  s.set_error_handler([](const httplib::Request&, httplib::Response& res) {
    if (res.body.empty()) res.set_content(std::to_string(res.status) + "\n", "text/plain");
  });

  m.listen();
}

Dashboard::~Dashboard() {
  Impl& m = *impl_;
  m.ended.store(true);
  while (!m.listen_done.load()) {  // stop() is a no-op until listening has begun
    m.server.stop();
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  m.listener.join();
}

int Dashboard::port() const { return impl_->port; }
const std::string& Dashboard::token() const { return impl_->opt.token; }
std::string Dashboard::url() const {
  const std::string& h = impl_->opt.listen.host;
  const std::string host = h == "0.0.0.0"                     ? "127.0.0.1"
                           : h == "::"                        ? "[::1]"
                           : h.find(':') != std::string::npos ? "[" + h + "]"
                                                              : h;
  return "http://" + host + ":" + std::to_string(impl_->port) + "/";
}
void Dashboard::on_frame(const app::RunSnapshot& snapshot) { impl_->on_frame(snapshot); }
std::optional<control::Command> Dashboard::take_command() { return impl_->take_command(); }
std::optional<app::SettingsChange> Dashboard::take_settings() { return impl_->take_settings(); }
void Dashboard::settings_result(bool applied, const std::string& message) {
  impl_->settings_result(applied, message);
}
void Dashboard::on_end() { impl_->ended.store(true); }
long Dashboard::frames_received() const { return impl_->received.load(); }
long Dashboard::frames_taken() const { return impl_->taken.load(); }
void Dashboard::post_command(control::Command c) { impl_->post(c); }

}  // namespace mealassist::web
