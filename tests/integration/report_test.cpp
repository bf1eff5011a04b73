// The run report's text (src/app/run_report.hpp, pure): bounded samples on long runs, every
// safety event with its thumbnails, escaped text, nothing fetched.
#include <gtest/gtest.h>

#include <string>

#include "app/run_report.hpp"

using namespace mealassist::app;

namespace {

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + 1))
    ++n;
  return n;
}

TEST(ReportHtml, ALongRunKeepsAtMostTheSampleLimitAndEveryNthPair) {
  ReportData d;
  for (std::int64_t i = 0; i < 100000; ++i) {
    ReportSample s;
    s.t_s = static_cast<double>(i) / 30.0;
    d.add_sample(s, i);
  }
  EXPECT_LE(d.samples.size(), ReportData::kMaxSamples);
  EXPECT_GE(d.samples.size(), ReportData::kMaxSamples / 2);
  EXPECT_EQ(d.sample_stride, 8);
  for (std::size_t k = 1; k < d.samples.size(); ++k)
    EXPECT_NEAR(d.samples[k].t_s - d.samples[k - 1].t_s, 8.0 / 30.0, 1e-9);
}

TEST(ReportHtml, HoldsEverySafetyEventWithItsThumbnailsAndEscapesText) {
  ReportData d;
  d.title = "run: <scene> & co";
  d.duration_s = 10;
  d.state_names = {"home", "waiting"};
  d.states = {{0.0, 0}, {2.0, 1}};
  for (int i = 0; i < 5; ++i) d.add_latency(1.0 + 0.1 * i);
  for (int i = 0; i < 3; ++i) {
    ReportSafety s;
    s.t_s = 2.0 + i;
    s.frame = 60 + 30 * i;
    s.trigger = "face_lost";
    s.thumbs.push_back({s.frame, s.t_s, "QUJD"});
    d.safety.push_back(s);
  }
  const std::string html = report_html(d);
  EXPECT_EQ(count(html, "class='safety-event'"), 3u);
  EXPECT_EQ(count(html, "data:image/jpeg;base64,QUJD"), 3u);
  EXPECT_NE(html.find("run: &lt;scene&gt; &amp; co"), std::string::npos);
  EXPECT_EQ(html.find("<scene>"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_NE(html.find("id='latency'"), std::string::npos);
}

TEST(ReportHtml, Base64MatchesTheStandardAlphabetAndPadding) {
  const unsigned char a[] = {'M', 'a', 'n'};
  EXPECT_EQ(base64(a, 3), "TWFu");
  EXPECT_EQ(base64(a, 2), "TWE=");
  EXPECT_EQ(base64(a, 1), "TQ==");
  EXPECT_EQ(base64(a, 0), "");
}

}  // namespace
