#include "mealassist/stereo/camera.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace mealassist::stereo {

NormalizedPoint distort(const LensDistortion& d, NormalizedPoint p) {
  const double r2 = p.x * p.x + p.y * p.y;
  const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  return {p.x * radial + 2.0 * d.p1 * p.x * p.y + d.p2 * (r2 + 2.0 * p.x * p.x),
          p.y * radial + d.p1 * (r2 + 2.0 * p.y * p.y) + 2.0 * d.p2 * p.x * p.y};
}

LensFold lens_fold(const LensDistortion& d) {
  constexpr double kMaxIdealRadius = 3.0;  // ~143 deg field of view: beyond any webcam
  LensFold f{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  if (d.k1 >= 0 && d.k2 >= 0 && d.k3 >= 0) return f;  // r_d grows everywhere
  // The first r where d r_d / d r = 1 + 3 k1 r^2 + 5 k2 r^4 + 7 k3 r^6 reaches 0.
  auto slope = [&](double r) {
    const double r2 = r * r;
    return 1.0 + r2 * (3.0 * d.k1 + r2 * (5.0 * d.k2 + r2 * 7.0 * d.k3));
  };
  constexpr int kSteps = 3000;
  double prev = 0.0;
  for (int i = 1; i <= kSteps; ++i) {
    const double r = kMaxIdealRadius * i / kSteps;
    if (slope(r) > 0.0) {
      prev = r;
      continue;
    }
    double lo = prev, hi = r;  // bisect the sign change
    for (int k = 0; k < 60; ++k) (slope(0.5 * (lo + hi)) > 0.0 ? lo : hi) = 0.5 * (lo + hi);
    const double r2 = lo * lo;
    f.ideal_radius = lo;
    f.distorted_radius = lo * (1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3)));
    return f;
  }
  return f;
}

namespace {
// lens_fold() of the last few lenses (a run uses two): it costs a scan, undistort() is per pixel.
const LensFold& cached_fold(const LensDistortion& d) {
  struct Entry {
    double k1, k2, k3;
    LensFold fold;
  };
  thread_local std::array<Entry, 4> cache{};
  thread_local std::size_t used = 0, next = 0;
  for (std::size_t i = 0; i < used; ++i)
    if (cache[i].k1 == d.k1 && cache[i].k2 == d.k2 && cache[i].k3 == d.k3) return cache[i].fold;
  Entry& e = cache[next];
  e = {d.k1, d.k2, d.k3, lens_fold(d)};
  next = (next + 1) % cache.size();
  used = std::min(used + 1, cache.size());
  return e.fold;
}
}  // namespace

bool undistort(const LensDistortion& d, NormalizedPoint distorted, NormalizedPoint& ideal) {
  if (!std::isfinite(distorted.x) || !std::isfinite(distorted.y)) return false;
  const LensFold& fold = cached_fold(d);
  if (std::hypot(distorted.x, distorted.y) >= fold.distorted_radius) return false;
  double x = distorted.x, y = distorted.y;
  for (int i = 0; i < 50; ++i) {
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
    if (!(radial > 0.05)) return false;  // past the lens model's fold-over
    const double dx = 2.0 * d.p1 * x * y + d.p2 * (r2 + 2.0 * x * x);
    const double dy = d.p1 * (r2 + 2.0 * y * y) + 2.0 * d.p2 * x * y;
    const double nx = (distorted.x - dx) / radial, ny = (distorted.y - dy) / radial;
    const double step = std::abs(nx - x) + std::abs(ny - y);
    x = nx;
    y = ny;
    if (step < 1e-13) break;
  }
  const NormalizedPoint back = distort(d, {x, y});
  if (!(std::abs(back.x - distorted.x) < 1e-9 && std::abs(back.y - distorted.y) < 1e-9))
    return false;                                           // did not converge
  if (std::hypot(x, y) >= fold.ideal_radius) return false;  // the folded branch
  ideal = {x, y};
  return true;
}

PixelPoint normalized_to_pixel(const CameraIntrinsics& cam, NormalizedPoint ideal) {
  const NormalizedPoint d = distort(cam.distortion, ideal);
  return {cam.cx_px + cam.fx_px * d.x, cam.cy_px + cam.fy_px * d.y};
}

bool pixel_to_normalized(const CameraIntrinsics& cam, PixelPoint pixel, NormalizedPoint& ideal) {
  return undistort(cam.distortion,
                   {(pixel.x_px - cam.cx_px) / cam.fx_px, (pixel.y_px - cam.cy_px) / cam.fy_px},
                   ideal);
}

bool undistort_pixel(const CameraIntrinsics& cam, PixelPoint pixel, PixelPoint& undistorted) {
  NormalizedPoint n;
  if (!pixel_to_normalized(cam, pixel, n)) return false;
  undistorted = {cam.cx_px + cam.fx_px * n.x, cam.cy_px + cam.fy_px * n.y};
  return true;
}

bool inside_image(const CameraIntrinsics& cam, PixelPoint p) {
  return p.x_px >= -0.5 && p.y_px >= -0.5 && p.x_px <= cam.width_px - 0.5 &&
         p.y_px <= cam.height_px - 0.5;
}

}  // namespace mealassist::stereo
