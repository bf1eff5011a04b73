#include "mealassist/io/stereo_plots.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "mealassist/common/error.hpp"

namespace mealassist::io {

namespace {

const cv::Scalar kColours[] = {
    {200, 80, 0}, {0, 140, 0}, {0, 0, 220}, {160, 0, 160}, {0, 140, 200}};

std::string fmt(double v, int prec) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(prec) << v;
  return s.str();
}

void save(const std::string& path, const cv::Mat& img, std::vector<std::string>& written) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, img);
  } catch (const cv::Exception&) {
  }
  if (!ok) throw IoError("cannot write plot '" + path + "'");
  written.push_back(path);
}

void text(cv::Mat& img, const std::string& s, cv::Point p, double scale = 0.45,
          cv::Scalar c = {0, 0, 0}) {
  cv::putText(img, s, p, cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
}

// Fig. 2.14: per Z, true grid (circles) and measured points (crosses), errors magnified.
cv::Mat grid_figure(const ModelGridResults& r, double magnify) {
  const int panel_w = 300, panel_h = 220;
  const int n = static_cast<int>(r.second.size());
  cv::Mat img(panel_h + 40, std::max(1, n) * panel_w, CV_8UC3, cv::Scalar(255, 255, 255));
  text(img,
       "model " + r.first + ": true grid (o) and measured (+) in X-Y, errors x" + fmt(magnify, 0) +
           "; mean measured Z per panel",
       {8, 18});
  for (int k = 0; k < n; ++k) {
    const auto& d = r.second[static_cast<size_t>(k)];
    const cv::Point origin(k * panel_w + panel_w / 2, 40 + panel_h / 2);
    const double s = 0.9;  // px per mm
    cv::rectangle(img, {k * panel_w + 5, 30}, {(k + 1) * panel_w - 5, 30 + panel_h},
                  {180, 180, 180});
    double zsum = 0;
    int zn = 0;
    for (const auto& p : d.points) {
      // Rig X points to the cameras' left: draw as seen by the cameras (X to the left).
      const cv::Point t(origin.x - static_cast<int>(std::lround(p.truth_mm.x_mm * s)),
                        origin.y - static_cast<int>(std::lround(p.truth_mm.y_mm * s)));
      cv::circle(img, t, 6, {150, 150, 150}, 1, cv::LINE_AA);
      if (!p.measured.ok()) continue;
      const double ex = p.measured.point_rig_mm.x_mm - p.truth_mm.x_mm;
      const double ey = p.measured.point_rig_mm.y_mm - p.truth_mm.y_mm;
      const cv::Point m(t.x - static_cast<int>(std::lround(ex * s * magnify)),
                        t.y - static_cast<int>(std::lround(ey * s * magnify)));
      cv::drawMarker(img, m, kColours[0], cv::MARKER_CROSS, 8, 1, cv::LINE_AA);
      zsum += p.measured.point_rig_mm.z_mm;
      ++zn;
    }
    text(img,
         "Z = " + fmt(d.z_mm, 0) + " mm, n = " + std::to_string(d.points_measured) + "/" +
             std::to_string(d.points_total),
         {k * panel_w + 12, 48});
    if (zn) text(img, "mean Z " + fmt(zsum / zn, 1) + " mm", {k * panel_w + 12, 30 + panel_h - 10});
  }
  return img;
}

// Fig. 2.15: mean (thin) and worst (thick) |error| against Z, one panel per axis.
cv::Mat error_figure(const std::vector<ModelGridResults>& results) {
  const int pw = 360, ph = 300, left = 60, top = 40, bottom = 40;
  cv::Mat img(ph + 70, 3 * pw, CV_8UC3, cv::Scalar(255, 255, 255));
  const char* axes[] = {"X", "Y", "Z"};
  double zmin = 1e9, zmax = -1e9;
  for (const auto& r : results)
    for (const auto& d : r.second) zmin = std::min(zmin, d.z_mm), zmax = std::max(zmax, d.z_mm);
  if (!(zmax > zmin)) zmax = zmin + 1;
  for (int a = 0; a < 3; ++a) {
    double emax = 0.1;
    for (const auto& r : results)
      for (const auto& d : r.second)
        emax = std::max(emax, a == 0 ? d.x.worst_mm : a == 1 ? d.y.worst_mm : d.z.worst_mm);
    emax *= 1.1;
    const int x0 = a * pw + left, x1 = (a + 1) * pw - 15, y0 = top, y1 = ph - bottom + top;
    cv::rectangle(img, {x0, y0}, {x1, y1}, {0, 0, 0});
    text(img, std::string("|error| in ") + axes[a] + " [mm] vs Z [mm]", {x0, y0 - 10});
    text(img, fmt(emax, 1), {x0 - 45, y0 + 5}, 0.4);
    text(img, "0", {x0 - 15, y1}, 0.4);
    text(img, fmt(zmin, 0), {x0 - 10, y1 + 16}, 0.4);
    text(img, fmt(zmax, 0), {x1 - 25, y1 + 16}, 0.4);
    auto pt = [&](double z, double e) {
      return cv::Point(x0 + static_cast<int>((z - zmin) / (zmax - zmin) * (x1 - x0)),
                       y1 - static_cast<int>(e / emax * (y1 - y0)));
    };
    for (size_t m = 0; m < results.size(); ++m) {
      const cv::Scalar col = kColours[m % 5];
      cv::Point prev_mean, prev_worst;
      for (size_t i = 0; i < results[m].second.size(); ++i) {
        const auto& d = results[m].second[i];
        const auto& e = a == 0 ? d.x : a == 1 ? d.y : d.z;
        const cv::Point pm = pt(d.z_mm, e.mean_mm), pw2 = pt(d.z_mm, e.worst_mm);
        cv::circle(img, pw2, 3, col, cv::FILLED, cv::LINE_AA);
        cv::circle(img, pm, 2, col, 1, cv::LINE_AA);
        if (i) {
          cv::line(img, prev_worst, pw2, col, 2, cv::LINE_AA);
          cv::line(img, prev_mean, pm, col, 1, cv::LINE_AA);
        }
        prev_mean = pm;
        prev_worst = pw2;
      }
    }
  }
  for (size_t m = 0; m < results.size(); ++m)
    text(img, results[m].first + " (thick: worst, thin: mean)",
         {10 + static_cast<int>(m) * 330, ph + 55}, 0.45, kColours[m % 5]);
  return img;
}

}  // namespace

std::vector<std::string> write_grid_plots(const std::string& dir,
                                          const std::vector<ModelGridResults>& results) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (!std::filesystem::is_directory(dir))
    throw IoError("cannot create output directory '" + dir + "'");
  std::vector<std::string> written;
  for (const auto& r : results)
    save((std::filesystem::path(dir) / ("grid_xy_" + r.first + ".png")).string(),
         grid_figure(r, 10.0), written);
  save((std::filesystem::path(dir) / "grid_error_vs_z.png").string(), error_figure(results),
       written);
  const std::string csv = (std::filesystem::path(dir) / "grid_points.csv").string();
  std::ofstream f(csv);
  if (!f) throw IoError("cannot write '" + csv + "'");
  f << "model,z_nominal_mm,true_x_mm,true_y_mm,true_z_mm,x_mm,y_mm,z_mm,status,reprojection_px,"
       "epipolar_px\n";
  for (const auto& r : results)
    for (const auto& d : r.second)
      for (const auto& p : d.points)
        f << r.first << ',' << d.z_mm << ',' << p.truth_mm.x_mm << ',' << p.truth_mm.y_mm << ','
          << p.truth_mm.z_mm << ',' << p.measured.point_rig_mm.x_mm << ','
          << p.measured.point_rig_mm.y_mm << ',' << p.measured.point_rig_mm.z_mm << ','
          << stereo::to_string(p.measured.status) << ',' << p.measured.reprojection_px << ','
          << p.measured.epipolar_px << '\n';
  if (!f) throw IoError("cannot write '" + csv + "'");
  written.push_back(csv);
  return written;
}

}  // namespace mealassist::io
