// Small plain geometry types of the vision module. All in pixels, image frame: x to the right,
// y down; pixel (x, y) has its centre at (x, y), as in OpenCV (a centroid is the mean of the
// pixel indices).
#pragma once

namespace mealassist::vision {

/// A point in pixels (image frame).
struct PointF {
  double x = 0.0;
  double y = 0.0;
};

/// An axis-aligned rectangle in whole pixels: columns x .. x + width - 1, rows y .. y + height - 1.
struct RectI {
  int x = 0;
  int y = 0;
  int width = 0;
  int height = 0;

  bool empty() const noexcept { return width <= 0 || height <= 0; }
  int area() const noexcept { return empty() ? 0 : width * height; }
  bool contains(int px, int py) const noexcept {
    return px >= x && py >= y && px < x + width && py < y + height;
  }
};

/// A rotated rectangle: centre, side lengths, and the angle of its `width` side against the
/// image x axis (radians, positive turns x towards y, i.e. clockwise on screen).
struct RotatedRectF {
  PointF centre;
  double width_px = 0.0;   ///< along the nostril axis
  double height_px = 0.0;  ///< along the perpendicular bisector (downwards on an upright face)
  double angle_rad = 0.0;
};

}  // namespace mealassist::vision
