// Tiny fixed-size 3-vector / 3x3 helpers for the stereo maths (row-major std::array).
#pragma once

#include <array>
#include <cmath>

namespace mealassist::stereo::detail {

using V3 = std::array<double, 3>;
using M3 = std::array<double, 9>;

inline V3 mul(const M3& m, const V3& v) {
  return {m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
          m[6] * v[0] + m[7] * v[1] + m[8] * v[2]};
}
inline V3 mul_t(const M3& m, const V3& v) {  // transpose(m) * v
  return {m[0] * v[0] + m[3] * v[1] + m[6] * v[2], m[1] * v[0] + m[4] * v[1] + m[7] * v[2],
          m[2] * v[0] + m[5] * v[1] + m[8] * v[2]};
}
inline M3 mul(const M3& a, const M3& b) {
  M3 r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      r[i * 3 + j] = a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
  return r;
}
inline M3 transpose(const M3& m) { return {m[0], m[3], m[6], m[1], m[4], m[7], m[2], m[5], m[8]}; }
inline V3 sub(const V3& a, const V3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline V3 add(const V3& a, const V3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
inline V3 scale(const V3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
inline double dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline V3 cross(const V3& a, const V3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double norm(const V3& a) { return std::sqrt(dot(a, a)); }
inline V3 normalized(const V3& a) { return scale(a, 1.0 / norm(a)); }

inline M3 rot_y(double a) {  // turns +Z toward +X for a > 0
  const double c = std::cos(a), s = std::sin(a);
  return {c, 0, s, 0, 1, 0, -s, 0, c};
}
inline M3 rot_x(double e) {  // turns +Z toward +Y for e > 0
  const double c = std::cos(e), s = std::sin(e);
  return {1, 0, 0, 0, c, s, 0, -s, c};
}
inline M3 rot_z(double g) {  // turns +X toward +Y for g > 0
  const double c = std::cos(g), s = std::sin(g);
  return {c, -s, 0, s, c, 0, 0, 0, 1};
}
/// Camera axes (x right, y down, z forward) -> rig-aligned axes (X left, Y up, Z forward).
inline constexpr M3 kCamToRigAxes{-1, 0, 0, 0, -1, 0, 0, 0, 1};

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

}  // namespace mealassist::stereo::detail
