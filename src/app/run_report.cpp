// The run report (run_report.hpp): HTML with inline SVG, no scripts.
#include "run_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "mealassist/common/text.hpp"

namespace mealassist::app {

namespace {

const char* kStateColours[] = {"#9aa5b1", "#4c9be8", "#f0a030", "#e8d040",
                               "#d0603a", "#b03a8a", "#46b07a", "#d62728"};

std::string esc(const std::string& s) { return html_escape(s); }

std::string num(double v, int decimals = 1) {
  if (!std::isfinite(v)) return "-";
  if (std::fabs(v) < 0.5 * std::pow(10.0, -decimals)) v = 0.0;  // no "-0"
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}

// Tick step of about n ticks over span: 1, 2 or 5 times a power of ten.
double tick_step(double span, int n) {
  if (!(span > 0)) return 1.0;
  const double raw = span / n;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (raw <= m * p) return m * p;
  return 10 * p;
}

struct Series {
  std::string name, colour;
  bool dashed = false;
  std::vector<std::pair<double, double>> pts;  // NaN y breaks the line
};

struct Frame {  // plot area and data ranges
  double w = 900, h = 170, left = 60, right = 12, top = 22, bottom = 26;
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  double px(double x) const { return left + (x - x0) / (x1 - x0) * (w - left - right); }
  double py(double y) const { return top + (1.0 - (y - y0) / (y1 - y0)) * (h - top - bottom); }
};

void axes(std::ostringstream& o, const Frame& f, const std::string& title,
          const std::string& unit) {
  o << "<rect x='" << f.left << "' y='" << f.top << "' width='" << (f.w - f.left - f.right)
    << "' height='" << (f.h - f.top - f.bottom) << "' fill='#fcfcfd' stroke='#c8ccd2'/>";
  o << "<text x='" << f.left << "' y='14' class='pt'>" << esc(title)
    << (unit.empty() ? "" : " (" + esc(unit) + ")") << "</text>";
  const double xs = tick_step(f.x1 - f.x0, 10);
  for (double x = std::ceil(f.x0 / xs) * xs; x <= f.x1 + 1e-9; x += xs) {
    o << "<line x1='" << num(f.px(x)) << "' x2='" << num(f.px(x)) << "' y1='" << f.top << "' y2='"
      << (f.h - f.bottom) << "' class='g'/><text x='" << num(f.px(x)) << "' y='"
      << (f.h - f.bottom + 14) << "' class='tx'>" << num(x, xs < 1 ? 1 : 0) << "</text>";
  }
  const double ys = tick_step(f.y1 - f.y0, 4);
  for (double y = std::ceil(f.y0 / ys) * ys; y <= f.y1 + 1e-9; y += ys) {
    o << "<line x1='" << f.left << "' x2='" << (f.w - f.right) << "' y1='" << num(f.py(y))
      << "' y2='" << num(f.py(y)) << "' class='g'/><text x='" << (f.left - 4) << "' y='"
      << num(f.py(y) + 4) << "' class='ty'>" << num(y, ys < 1 ? (ys < 0.1 ? 2 : 1) : 0)
      << "</text>";
  }
}

std::string line_plot(const std::string& title, const std::string& unit, double t0, double t1,
                      const std::vector<Series>& series,
                      const std::string& xlabel = "run time (s)") {
  Frame f;
  f.x0 = t0;
  f.x1 = t1 > t0 ? t1 : t0 + 1;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const Series& s : series)
    for (const auto& p : s.pts)
      if (std::isfinite(p.second)) {
        lo = std::min(lo, p.second);
        hi = std::max(hi, p.second);
      }
  if (!std::isfinite(lo)) lo = 0, hi = 1;
  const double pad = std::max(1e-3, (hi - lo) * 0.08);
  f.y0 = lo - pad;
  f.y1 = hi + pad;
  std::ostringstream o;
  o << "<svg class='plot' viewBox='0 0 " << f.w << " " << f.h << "' width='" << f.w << "' height='"
    << f.h << "' xmlns='http://www.w3.org/2000/svg' role='img' aria-label='" << esc(title) << "'>";
  axes(o, f, title, unit);
  double lx = f.w - f.right - 6;
  for (auto it = series.rbegin(); it != series.rend(); ++it) {  // legend, right to left
    o << "<text x='" << lx << "' y='14' class='lg' style='text-anchor:end' fill='" << it->colour
      << "'>" << esc(it->name) << "</text>";
    lx -= 16 + 6.5 * static_cast<double>(it->name.size());
  }
  for (const Series& s : series) {
    std::string d;
    bool pen = false;
    for (const auto& p : s.pts) {
      if (!std::isfinite(p.second)) {
        pen = false;
        continue;
      }
      d += pen ? 'L' : 'M';
      d += num(f.px(p.first));
      d += ' ';
      d += num(f.py(p.second));
      d += ' ';
      pen = true;
    }
    if (d.empty()) continue;
    o << "<path d='" << d << "' fill='none' stroke='" << s.colour << "' stroke-width='1.3'"
      << (s.dashed ? " stroke-dasharray='4 3'" : "") << "/>";
  }
  o << "<text x='" << (f.w - f.right) << "' y='" << (f.h - 2)
    << "' class='tx' style='text-anchor:end'>" << esc(xlabel) << "</text></svg>";
  return o.str();
}

std::string state_timeline(const ReportData& d, double t0, double t1) {
  Frame f;
  f.h = 74;
  f.bottom = 34;
  f.x0 = t0;
  f.x1 = t1 > t0 ? t1 : t0 + 1;
  std::ostringstream o;
  o << "<svg class='plot' id='states' viewBox='0 0 " << f.w << " " << f.h << "' width='" << f.w
    << "' height='" << f.h
    << "' xmlns='http://www.w3.org/2000/svg' role='img' aria-label='controller state timeline'>";
  o << "<text x='" << f.left << "' y='14' class='pt'>controller state</text>";
  for (std::size_t i = 0; i < d.states.size(); ++i) {
    const double a = d.states[i].first, b = i + 1 < d.states.size() ? d.states[i + 1].first : f.x1;
    const std::uint8_t s = d.states[i].second;
    const std::string name = s < d.state_names.size() ? d.state_names[s] : std::to_string(s);
    o << "<rect x='" << num(f.px(a)) << "' y='" << f.top << "' width='"
      << num(std::max(0.5, f.px(b) - f.px(a))) << "' height='" << (f.h - f.top - f.bottom)
      << "' fill='" << kStateColours[s % 8] << "'><title>" << esc(name) << " " << num(a, 2)
      << " .. " << num(b, 2) << " s</title></rect>";
  }
  double lx = f.left;
  for (std::size_t s = 0; s < d.state_names.size(); ++s) {
    o << "<rect x='" << lx << "' y='" << (f.h - 14) << "' width='10' height='10' fill='"
      << kStateColours[s % 8] << "'/><text x='" << (lx + 13) << "' y='" << (f.h - 5)
      << "' class='lg'>" << esc(d.state_names[s]) << "</text>";
    lx += 22 + 7.0 * static_cast<double>(d.state_names[s].size());
  }
  const double xs = tick_step(f.x1 - f.x0, 10);
  for (double x = std::ceil(f.x0 / xs) * xs; x <= f.x1 + 1e-9; x += xs)
    o << "<text x='" << num(f.px(x)) << "' y='" << (f.h - f.bottom + 12) << "' class='tx'>"
      << num(x, xs < 1 ? 1 : 0) << "</text>";
  for (const ReportSafety& s : d.safety)
    o << "<line x1='" << num(f.px(s.t_s)) << "' x2='" << num(f.px(s.t_s)) << "' y1='" << (f.top - 4)
      << "' y2='" << (f.h - f.bottom) << "' stroke='#111' stroke-width='1.5'><title>"
      << esc(s.trigger) << " at " << num(s.t_s, 2) << " s</title></line>";
  o << "</svg>";
  return o.str();
}

std::string latency_histogram(const ReportData& d) {
  Frame f;
  f.h = 190;
  const int n = ReportData::kLatencyBuckets;
  // Shown up to 1.5 x the 99th percentile (at least 5 ms); the pairs beyond are counted.
  const int shown =
      std::min(n, std::max(50, static_cast<int>(std::ceil(d.latency_p99_ms * 15.0)) + 1));
  std::uint32_t top = 1, beyond = 0;
  for (int i = 0; i < n; ++i) {
    if (i < shown)
      top = std::max(top, d.latency_counts[static_cast<std::size_t>(i)]);
    else
      beyond += d.latency_counts[static_cast<std::size_t>(i)];
  }
  f.x0 = 0;
  f.x1 = shown * 0.1;
  f.y0 = 0;
  f.y1 = top * 1.08;
  std::ostringstream o;
  o << "<svg class='plot' id='latency' viewBox='0 0 " << f.w << " " << f.h << "' width='" << f.w
    << "' height='" << f.h
    << "' xmlns='http://www.w3.org/2000/svg' role='img' aria-label='latency histogram'>";
  axes(o, f,
       "frame pair to controller answer: pairs per 0.1 ms" +
           (beyond ? " (" + std::to_string(beyond) + " pairs above " + num(shown * 0.1) +
                         " ms not drawn)"
                   : std::string()),
       "");
  for (int i = 0; i < shown; ++i) {
    const std::uint32_t c = d.latency_counts[static_cast<std::size_t>(i)];
    if (!c) continue;
    o << "<rect x='" << num(f.px(i * 0.1) + 0.5) << "' y='" << num(f.py(c)) << "' width='"
      << num(std::max(1.0, f.px(0.1) - f.px(0) - 1)) << "' height='" << num(f.py(0) - f.py(c))
      << "' fill='#4c78a8'><title>" << num(i * 0.1) << " .. " << num(i * 0.1 + 0.1) << " ms: " << c
      << "</title></rect>";
  }
  for (auto [v, name] : {std::pair{d.latency_p50_ms, "p50"}, std::pair{d.latency_p90_ms, "p90"}}) {
    if (v > f.x1) continue;
    o << "<line x1='" << num(f.px(v)) << "' x2='" << num(f.px(v)) << "' y1='" << f.top << "' y2='"
      << (f.h - f.bottom) << "' stroke='#d62728' stroke-dasharray='3 3'/><text x='"
      << num(f.px(v) + 3) << "' y='" << (f.top + 12) << "' class='lg' fill='#d62728'>" << name
      << " " << num(v, 2) << " ms</text>";
  }
  o << "<text x='" << (f.w - f.right) << "' y='" << (f.h - 2)
    << "' class='tx' style='text-anchor:end'>ms</text></svg>";
  return o.str();
}

}  // namespace

void ReportData::add_sample(const ReportSample& s, std::int64_t count) {
  if (count % sample_stride != 0) return;
  if (samples.size() >= kMaxSamples) {
    std::size_t k = 0;
    for (std::size_t i = 0; i < samples.size(); i += 2) samples[k++] = samples[i];
    samples.resize(k);
    sample_stride *= 2;
    if (count % sample_stride != 0) return;
  }
  samples.push_back(s);
}

void ReportData::add_latency(double ms) {
  const int b = static_cast<int>(std::floor(std::max(0.0, ms) * 10.0));
  ++latency_counts[static_cast<std::size_t>(std::min(b, kLatencyBuckets - 1))];
}

std::string base64(const unsigned char* p, std::size_t n) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string o;
  o.reserve((n + 2) / 3 * 4);
  for (std::size_t i = 0; i < n; i += 3) {
    const unsigned v =
        (p[i] << 16) | ((i + 1 < n ? p[i + 1] : 0) << 8) | (i + 2 < n ? p[i + 2] : 0);
    o += t[(v >> 18) & 63];
    o += t[(v >> 12) & 63];
    o += i + 1 < n ? t[(v >> 6) & 63] : '=';
    o += i + 2 < n ? t[v & 63] : '=';
  }
  return o;
}

std::string report_html(const ReportData& d) {
  std::ostringstream o;
  o << "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'><title>mealassist report: "
    << esc(d.title)
    << "</title>\n<style>body{font:14px/1.45 "
       "system-ui,sans-serif;margin:24px;color:#1d232a;max-width:960px}"
       "h1{font-size:20px}h2{font-size:16px;margin-top:26px}table{border-collapse:collapse}"
       "td,th{border:1px solid #d4d8dd;padding:3px 8px;text-align:left}th{background:#f1f3f5}"
       ".plot{display:block;margin:6px 0}.pt{font:600 12px sans-serif}.tx{font:10px "
       "sans-serif;text-anchor:middle;fill:#555}"
       ".ty{font:10px sans-serif;text-anchor:end;fill:#555}.lg{font:11px sans-serif}"
       ".g{stroke:#eceef1}.note{background:#fff4d6;border:1px solid #e8c15a;padding:6px 10px}"
       ".thumbs{display:flex;gap:6px;flex-wrap:wrap}.thumbs figure{margin:0;font-size:11px}"
       ".thumbs img{display:block;border:2px solid #ccc}.thumbs .at "
       "img{border-color:#d62728}</style></head><body>\n";
  o << "<h1>mealassist report: " << esc(d.title) << "</h1>\n";
  o << "<table id='overview'><tr><th>source</th><td>" << esc(d.source)
    << "</td></tr><tr><th>run time</th><td>" << num(d.duration_s, 2)
    << " s</td></tr><tr><th>bites completed</th><td>" << d.bites
    << "</td></tr><tr><th>final state</th><td>" << esc(d.final_state)
    << "</td></tr><tr><th>pairs processed / dropped</th><td>" << d.frames_processed << " / "
    << d.frames_dropped << "</td></tr><tr><th>safety events</th><td>" << d.safety.size()
    << "</td></tr><tr><th>latency p50 / p90 / p99 / max</th><td>" << num(d.latency_p50_ms, 2)
    << " / " << num(d.latency_p90_ms, 2) << " / " << num(d.latency_p99_ms, 2) << " / "
    << num(d.latency_max_ms, 2) << " ms</td></tr><tr><th>generated</th><td>" << esc(d.generated_utc)
    << "</td></tr></table>\n";
  for (const std::string& n : d.notes) o << "<p class='note'>" << esc(n) << "</p>\n";

  const double t0 = 0, t1 = std::max(d.duration_s, d.samples.empty() ? 1.0 : d.samples.back().t_s);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  bool truth = false;
  for (const ReportSample& s : d.samples) truth = truth || s.has_truth;
  o << "<h2 id='mouth'>Mouth position (filtered, rig frame; gaps: no valid mouth)</h2>\n";
  const char* axis_names[] = {"X", "Y", "Z"};
  for (int k = 0; k < 3; ++k) {
    Series m{std::string("measured ") + axis_names[k], "#1f77b4", false, {}};
    Series tz{"truth Z", "#7f7f7f", true, {}};
    for (const ReportSample& s : d.samples) {
      const double v = k == 0 ? s.x_mm : k == 1 ? s.y_mm : s.z_mm;
      m.pts.push_back({s.t_s, s.mouth_valid ? v : nan});
      if (k == 2 && s.has_truth) tz.pts.push_back({s.t_s, s.truth_z_mm});
    }
    std::vector<Series> ss{m};
    if (k == 2 && truth) ss.push_back(tz);
    o << line_plot(std::string("mouth ") + axis_names[k], "mm", t0, t1, ss) << "\n";
  }
  o << "<h2 id='opening'>Mouth opening</h2>\n";
  {
    Series m{"measured (filtered)", "#2ca02c", false, {}},
        tr{"truth (drawn mouth)", "#7f7f7f", true, {}};
    for (const ReportSample& s : d.samples) {
      m.pts.push_back({s.t_s, s.opening >= 0 ? s.opening : nan});
      if (s.has_truth) tr.pts.push_back({s.t_s, s.truth_opening});
    }
    std::vector<Series> ss{m};
    if (truth) ss.push_back(tr);
    o << line_plot("opening (inner-lip gap / mouth width)", "", t0, t1, ss) << "\n";
  }
  o << "<h2 id='state'>Controller state</h2>\n" << state_timeline(d, t0, t1) << "\n";
  o << "<h2 id='latency-h'>Latency</h2>\n" << latency_histogram(d) << "\n";
  o << "<h2 id='safety'>Safety events (" << d.safety.size() << ")</h2>\n";
  if (d.safety.empty()) o << "<p>none</p>\n";
  for (std::size_t i = 0; i < d.safety.size(); ++i) {
    const ReportSafety& s = d.safety[i];
    o << "<div class='safety-event'><h3>" << (i + 1) << ". " << esc(s.trigger) << " at "
      << num(s.t_s, 3) << " s (frame " << s.frame << "): " << esc(s.from) << " &rarr; " << esc(s.to)
      << ", outcome " << esc(s.outcome)
      << (s.reaction_ms >= 0 ? ", reaction " + num(s.reaction_ms, 0) + " ms" : std::string())
      << (s.repeats > 0 ? ", repeated " + std::to_string(s.repeats) + " times" : std::string())
      << "</h3>\n";
    if (s.thumbs.empty()) o << "<p>(no thumbnails kept for this event)</p>\n";
    o << "<div class='thumbs'>";
    for (const ReportThumb& th : s.thumbs)
      o << "<figure" << (th.frame == s.frame ? " class='at'" : "") << "><img alt='frame "
        << th.frame << "' src='data:image/jpeg;base64," << th.jpeg_base64 << "'><figcaption>frame "
        << th.frame << ", " << num(th.t_s, 3) << " s</figcaption></figure>";
    o << "</div></div>\n";
  }
  o << "<p style='color:#777;font-size:12px'>Made by mealassist; self-contained (no scripts, "
       "nothing fetched). "
       "Every pair is in the histogram; the plots show "
    << (d.sample_stride == 1 ? std::string("every pair")
                             : "one pair in " + std::to_string(d.sample_stride))
    << ".</p>\n</body></html>\n";
  return o.str();
}

}  // namespace mealassist::app
