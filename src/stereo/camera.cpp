#include "mealassist/stereo/camera.hpp"

#include <cmath>

namespace mealassist::stereo {

NormalizedPoint distort(const LensDistortion& d, NormalizedPoint p) {
  const double r2 = p.x * p.x + p.y * p.y;
  const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  return {p.x * radial + 2.0 * d.p1 * p.x * p.y + d.p2 * (r2 + 2.0 * p.x * p.x),
          p.y * radial + d.p1 * (r2 + 2.0 * p.y * p.y) + 2.0 * d.p2 * p.x * p.y};
}

bool undistort(const LensDistortion& d, NormalizedPoint distorted, NormalizedPoint& ideal) {
  if (!std::isfinite(distorted.x) || !std::isfinite(distorted.y)) return false;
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
    return false;  // did not converge
  ideal = {x, y};
  return true;
}

PixelPoint normalized_to_pixel(const CameraIntrinsics& cam, NormalizedPoint ideal) {
  const NormalizedPoint d = distort(cam.distortion, ideal);
  return {cam.cx_px + cam.fx_px * d.x, cam.cy_px + cam.fy_px * d.y};
}

bool pixel_to_normalized(const CameraIntrinsics& cam, PixelPoint pixel, NormalizedPoint& ideal) {
  return undistort(cam.distortion,
                   {(pixel.x_px - cam.cx_px) / cam.fx_px, (pixel.y_px - cam.cy_px) / cam.fy_px}, ideal);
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
