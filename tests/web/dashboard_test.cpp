// The dashboard on its own: the token check, the asset lookup (nothing outside the embedded
// files), the API's answers, and the loop's side never waiting on the server.
#include "mealassist/web/dashboard.hpp"

#include <gtest/gtest.h>
#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "mealassist/app/run_config.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/web/access.hpp"

namespace mealassist::web {
namespace {

using json = nlohmann::json;

double now_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

// ---------------- access ----------------

TEST(WebAccess, ListenAddressForms) {
  ListenAddress a = parse_listen_address("");
  EXPECT_EQ(a.host, "127.0.0.1");
  EXPECT_EQ(a.port, 8080);
  a = parse_listen_address("9000");
  EXPECT_EQ(a.host, "127.0.0.1");
  EXPECT_EQ(a.port, 9000);
  a = parse_listen_address("0.0.0.0:0");
  EXPECT_EQ(a.host, "0.0.0.0");
  EXPECT_EQ(a.port, 0);
  a = parse_listen_address(":8081");
  EXPECT_EQ(a.host, "127.0.0.1");
  EXPECT_EQ(a.port, 8081);
  a = parse_listen_address("[::1]:8082");
  EXPECT_EQ(a.host, "::1");
  EXPECT_EQ(a.port, 8082);
  for (const char* bad :
       {"host:", "host:99999", "host:-1", "host:80x", "::1:80", "[::1]80", "a b:80", "x"})
    EXPECT_THROW(parse_listen_address(bad), UsageError) << bad;
}

TEST(WebAccess, Loopback) {
  EXPECT_TRUE(is_loopback("127.0.0.1"));
  EXPECT_TRUE(is_loopback("127.1.2.3"));
  EXPECT_TRUE(is_loopback("::1"));
  EXPECT_TRUE(is_loopback("localhost"));
  EXPECT_FALSE(is_loopback("0.0.0.0"));
  EXPECT_FALSE(is_loopback("192.168.1.10"));
}

TEST(WebAccess, RandomTokensAreLongAndDiffer) {
  std::set<std::string> seen;
  for (int i = 0; i < 20; ++i) {
    const std::string t = random_token();
    EXPECT_EQ(t.size(), 32u);
    EXPECT_EQ(t.find_first_not_of("0123456789abcdef"), std::string::npos);
    EXPECT_NO_THROW(check_token(t));
    seen.insert(t);
  }
  EXPECT_EQ(seen.size(), 20u);
}

TEST(WebAccess, TokenRules) {
  EXPECT_NO_THROW(check_token("abcdefgh"));
  EXPECT_NO_THROW(check_token("A-b_c.d~0123"));
  EXPECT_THROW(check_token("short"), UsageError);
  EXPECT_THROW(check_token(std::string(129, 'a')), UsageError);
  EXPECT_THROW(check_token("has space"), UsageError);
  EXPECT_THROW(check_token("quote\"inside"), UsageError);
  EXPECT_THROW(check_token("newline\nabc"), UsageError);
}

TEST(WebAccess, BearerMatchesOnlyTheExactToken) {
  const std::string t = "s3cret-token";
  EXPECT_TRUE(bearer_matches("Bearer s3cret-token", t));
  EXPECT_FALSE(bearer_matches("", t));
  EXPECT_FALSE(bearer_matches("s3cret-token", t));
  EXPECT_FALSE(bearer_matches("Bearer s3cret-toke", t));
  EXPECT_FALSE(bearer_matches("Bearer s3cret-tokenX", t));
  EXPECT_FALSE(bearer_matches("Bearer S3cret-token", t));
  EXPECT_FALSE(bearer_matches("Basic  s3cret-token", t));
  EXPECT_FALSE(bearer_matches("Bearer  s3cret-token", t));
  EXPECT_FALSE(bearer_matches("Bearer ", ""));  // an empty token never opens anything
  EXPECT_FALSE(bearer_matches("", ""));
}

// ---------------- assets ----------------

TEST(WebAssets, ThePageAndItsFilesAreEmbedded) {
  const std::vector<std::string_view> names = asset_names();
  for (const char* n : {"index.html", "app.js", "style.css"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  const Asset* page = find_asset("/");
  ASSERT_NE(page, nullptr);
  EXPECT_EQ(page->name, "index.html");
  EXPECT_EQ(page->content_type, "text/html; charset=utf-8");
  EXPECT_EQ(find_asset("/index.html"), page);
  EXPECT_NE(page->body.find("/assets/app.js"), std::string_view::npos);
  EXPECT_NE(page->body.find("/assets/style.css"), std::string_view::npos);
  const Asset* js = find_asset("/assets/app.js");
  ASSERT_NE(js, nullptr);
  EXPECT_EQ(js->content_type, "text/javascript; charset=utf-8");
  EXPECT_GT(js->body.size(), 1000u);
  ASSERT_NE(find_asset("/assets/style.css"), nullptr);
  EXPECT_EQ(find_asset("/assets/style.css")->content_type, "text/css; charset=utf-8");
  // the page needs nothing from elsewhere
  for (std::string_view n : names) {
    const Asset* a = find_asset("/assets/" + std::string(n));
    ASSERT_NE(a, nullptr) << n;
    EXPECT_EQ(a->body.find("http://"), std::string_view::npos) << n;
    EXPECT_EQ(a->body.find("https://"), std::string_view::npos) << n;
  }
}

TEST(WebAssets, NothingOutsideTheAssetsIsFound) {
  for (const char* p : {"",
                        "/assets/",
                        "/assets",
                        "/../../etc/passwd",
                        "/assets/../CMakeLists.txt",
                        "/assets/../../etc/passwd",
                        "/assets/%2e%2e/CMakeLists.txt",
                        "/assets/..%2fCMakeLists.txt",
                        "/assets/./app.js",
                        "/assets//app.js",
                        "/assets/app.js/",
                        "/assets/APP.JS",
                        "/web/app.js",
                        "/app.js",
                        "/etc/passwd",
                        "/CMakeLists.txt",
                        "/index.html/",
                        "//",
                        "/assets/index.html/../app.js",
                        "/assets/app.js?x",
                        "/assets/\\app.js"})
    EXPECT_EQ(find_asset(p), nullptr) << p;
}

// ---------------- the dashboard ----------------

app::RunSnapshot make_snapshot(std::int64_t frame) {
  static cv::Mat left(480, 640, CV_8UC3), right(480, 640, CV_8UC3);
  left.setTo(cv::Scalar(static_cast<double>(frame % 200), 60, 90));
  right.setTo(cv::Scalar(40, static_cast<double>(frame % 200), 90));
  app::RunSnapshot s;
  s.t_s = static_cast<double>(frame) / 30.0;
  s.frame = frame;
  s.left = left;
  s.right = right;
  s.state = control::State::waiting;
  s.fps = 30.0;
  s.observation.obs.mouth_valid = true;
  s.observation.obs.mouth_cam_mm = {0.0, -20.0, 450.0};
  s.observation.obs.opening = 0.1;
  s.observation.verdict = control::PairVerdict::ok;
  s.commanded.theta_rad = {1.2, 0.5, -0.1};
  return s;
}

DashboardOptions test_options(const std::string& token = "test-token-123") {
  DashboardOptions o;
  o.listen = {"127.0.0.1", 0};
  o.token = token;
  o.config = app::default_run_config();
  return o;
}

// The loop's half, as the feeding loop runs it: a tick every 20 ms polls commands and settings.
struct FakeLoop {
  explicit FakeLoop(Dashboard& d) : dash(d), thread([this] { run(); }) {}
  ~FakeLoop() {
    stop = true;
    thread.join();
  }
  void run() {
    while (!stop) {
      if (auto c = dash.take_command()) {
        std::lock_guard<std::mutex> lk(m);
        commands.push_back(*c);
      }
      if (auto s = dash.take_settings()) {
        const bool ok = !s->standoff_mm || (*s->standoff_mm >= 10 && *s->standoff_mm <= 150);
        dash.settings_result(ok, ok ? "applied" : "controller.standoff_mm out of range");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  std::vector<control::Command> taken() {
    std::lock_guard<std::mutex> lk(m);
    return commands;
  }
  Dashboard& dash;
  std::atomic<bool> stop{false};
  std::mutex m;
  std::vector<control::Command> commands;
  std::thread thread;
};

TEST(WebDashboard, ControlNeedsTheTokenReadingDoesNot) {
  Dashboard d(test_options());
  ASSERT_GT(d.port(), 0);
  EXPECT_EQ(d.url(), "http://127.0.0.1:" + std::to_string(d.port()) + "/");
  FakeLoop loop(d);
  d.on_frame(make_snapshot(1));
  httplib::Client c("127.0.0.1", d.port());
  auto r = c.Get("/api/state");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  const json s = json::parse(r->body);
  EXPECT_EQ(s["state"], "waiting");
  EXPECT_EQ(s["verdict"], "ok");
  EXPECT_TRUE(s["running"].get<bool>());
  EXPECT_FALSE(s["config"].empty());
  EXPECT_EQ(s["arm"]["counts"].size(), 3u);
  EXPECT_DOUBLE_EQ(s["settings"]["standoff_mm"].get<double>(),
                   app::default_run_config().controller.standoff_mm);
  r = c.Get("/api/frame/left.jpg");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "image/jpeg");
  EXPECT_EQ(r->get_header_value("X-Frame"), "1");
  ASSERT_GT(r->body.size(), 100u);
  EXPECT_EQ(static_cast<unsigned char>(r->body[0]), 0xFF);
  EXPECT_EQ(static_cast<unsigned char>(r->body[1]), 0xD8);

  const std::string body = R"({"command":"estop"})";
  r = c.Post("/api/command", body, "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  r = c.Post("/api/command", {{"Authorization", "Bearer wrong-token-1"}}, body, "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  r = c.Post("/api/settings", R"({"pause_s": 2})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 401);
  EXPECT_TRUE(loop.taken().empty());

  r = c.Post("/api/command", {{"Authorization", "Bearer test-token-123"}}, body,
             "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_TRUE(json::parse(r->body)["taken"].get<bool>());
  ASSERT_EQ(loop.taken().size(), 1u);
  EXPECT_EQ(loop.taken()[0], control::Command::estop);

  r = c.Post("/api/command", {{"Authorization", "Bearer test-token-123"}}, R"({"command":"fly"})",
             "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  r = c.Post("/api/command", {{"Authorization", "Bearer test-token-123"}}, "not json",
             "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
}

TEST(WebDashboard, SettingsGoThroughTheLoop) {
  Dashboard d(test_options());
  FakeLoop loop(d);
  httplib::Client c("127.0.0.1", d.port());
  const httplib::Headers auth{{"Authorization", "Bearer test-token-123"}};
  auto r =
      c.Post("/api/settings", auth, R"({"standoff_mm": 55, "pause_s": 2})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  json j = json::parse(r->body);
  EXPECT_DOUBLE_EQ(j["settings"]["standoff_mm"].get<double>(), 55.0);
  EXPECT_DOUBLE_EQ(j["settings"]["pause_s"].get<double>(), 2.0);
  r = c.Post("/api/settings", auth, R"({"standoff_mm": 500})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422);
  j = json::parse(r->body);
  EXPECT_FALSE(j["applied"].get<bool>());
  EXPECT_NE(j["message"].get<std::string>().find("standoff"), std::string::npos);
  EXPECT_DOUBLE_EQ(j["settings"]["standoff_mm"].get<double>(), 55.0);  // unchanged
  r = c.Post("/api/settings", auth, R"({"speed": 5})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  r = c.Post("/api/settings", auth, R"({"pause_s": "2"})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
}

TEST(WebDashboard, OnlyTheAssetsAreServed) {
  Dashboard d(test_options());
  httplib::Client c("127.0.0.1", d.port());
  auto r = c.Get("/");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_NE(r->body.find("EMERGENCY"), std::string::npos);
  r = c.Get("/assets/app.js");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  for (const char* p :
       {"/../../etc/passwd", "/assets/../CMakeLists.txt", "/assets/%2e%2e/CMakeLists.txt",
        "/etc/passwd", "/api/frame/middle.jpg", "/api", "/assets/"}) {
    r = c.Get(p);
    ASSERT_TRUE(r) << p;
    EXPECT_EQ(r->status, 404) << p;
    EXPECT_EQ(r->body.find("root:"), std::string::npos) << p;
  }
}

TEST(WebDashboard, TheEmergencyStopGoesAheadOfQueuedCommands) {
  Dashboard d(test_options());
  d.post_command(control::Command::start);
  d.post_command(control::Command::bite_now);
  d.post_command(control::Command::estop);
  d.post_command(control::Command::release);
  std::vector<control::Command> got;
  while (auto c = d.take_command()) got.push_back(*c);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0], control::Command::estop);
  EXPECT_EQ(got[1], control::Command::release);
}

TEST(WebDashboard, TheLoopNeverWaitsOnBrowsers) {
  DashboardOptions o = test_options();
  o.min_encode_interval_s = 0.0;  // every request encodes: the server's lock is held nearly always
  Dashboard d(o);
  d.on_frame(make_snapshot(0));
  std::atomic<bool> stop{false};
  std::atomic<long> answers{0};
  std::vector<std::thread> browsers;
  for (int b = 0; b < 6; ++b)
    browsers.emplace_back([&, b] {
      httplib::Client c("127.0.0.1", d.port());
      while (!stop) {
        auto r = c.Get(b % 3 == 0   ? "/api/state"
                       : b % 3 == 1 ? "/api/frame/left.jpg"
                                    : "/api/frame/right.jpg");
        if (r && r->status == 200) ++answers;
      }
    });
  while (answers < 20) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::vector<double> on_frame_ms, take_ms;
  for (int f = 1; f <= 300; ++f) {
    const app::RunSnapshot s = make_snapshot(f);
    double t0 = now_s();
    d.on_frame(s);
    on_frame_ms.push_back((now_s() - t0) * 1e3);
    t0 = now_s();
    (void)d.take_command();
    take_ms.push_back((now_s() - t0) * 1e3);
    std::this_thread::sleep_for(std::chrono::milliseconds(3));
  }
  stop = true;
  for (auto& t : browsers) t.join();
  std::sort(on_frame_ms.begin(), on_frame_ms.end());
  std::sort(take_ms.begin(), take_ms.end());
  // A copy of two 640x480 images takes well under a millisecond; a JPEG encode (which holds the
  // server's lock) a few. Waiting on the server would show in the median and in the 95th
  // percentile.
  EXPECT_LT(on_frame_ms[150], 2.0) << "median on_frame " << on_frame_ms[150] << " ms";
  EXPECT_LT(on_frame_ms[285], 5.0) << "95th percentile on_frame " << on_frame_ms[285] << " ms";
  EXPECT_LT(take_ms[285], 1.0) << "95th percentile take_command " << take_ms[285] << " ms";
  EXPECT_EQ(d.frames_received(), 301);
  // Frames the server was too busy for are dropped, not queued: never more taken than came
  // (on a quick machine the server may keep up with all of them).
  EXPECT_LE(d.frames_taken(), d.frames_received());
  EXPECT_GT(answers.load(), 20);
}

TEST(WebDashboard, TimelineCarriesEventsAndCommands) {
  Dashboard d(test_options());
  app::RunSnapshot s = make_snapshot(1);
  s.new_events = {
      R"({"t":0.5,"type":"controller","event":"transition","from":"waiting","to":"approaching","trigger":"mouth_open_confirmed"})"};
  d.on_frame(s);
  d.post_command(control::Command::pause);
  ASSERT_TRUE(d.take_command());
  d.on_frame(make_snapshot(2));
  httplib::Client c("127.0.0.1", d.port());
  auto r = c.Get("/api/state?since=-1");
  ASSERT_TRUE(r);
  json j = json::parse(r->body);
  ASSERT_EQ(j["events"].size(), 2u);
  EXPECT_EQ(j["events"][0]["trigger"], "mouth_open_confirmed");
  EXPECT_EQ(j["events"][0]["seq"], 1);
  EXPECT_EQ(j["events"][1]["type"], "command");
  EXPECT_EQ(j["events"][1]["command"], "pause");
  r = c.Get("/api/state?since=1");
  ASSERT_TRUE(r);
  j = json::parse(r->body);
  ASSERT_EQ(j["events"].size(), 1u);
  EXPECT_EQ(j["events"][0]["seq"], 2);
  EXPECT_EQ(j["history"]["t_s"].size(), 2u);
}

TEST(WebDashboard, ABusyAddressIsSaidInWords) {
  Dashboard a(test_options());
  DashboardOptions o = test_options();
  o.listen.port = a.port();
  try {
    Dashboard b(o);
    FAIL() << "a second dashboard on the same port";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(a.port())), std::string::npos);
  }
}

}  // namespace
}  // namespace mealassist::web
