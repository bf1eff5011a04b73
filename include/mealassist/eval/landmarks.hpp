// What the detector's outputs correspond to on the iBUG 300-W 68-point markup (0-based
// indices; see ../shared/data/README.md), and a head-pose estimate from the same points.
// Pixel coordinates, image frame, pixel centres on integers (OpenCV / dlib convention).
#pragma once

#include <array>
#include <opencv2/core.hpp>
#include <string_view>

namespace mealassist::eval {

/// 68 landmarks in iBUG 300-W order, 0-based pixel coordinates.
using Landmarks68 = std::array<cv::Point2f, 68>;

/// Nostrils, mouth and eyes derived from 68 points, in the same pixels.
struct FacePoints {
  cv::Point2f nostril_left;       ///< image-left nostril: mean of points 31, 32
  cv::Point2f nostril_right;      ///< image-right nostril: mean of points 34, 35
  cv::Point2f nostril_mid;        ///< mean of points 31..35
  cv::Point2f mouth_centre;       ///< mean of points 48..67
  double mouth_open_ratio = 0.0;  ///< mean inner-lip gap (61-67, 62-66, 63-65) / |48-54|
  double iod_px = 0.0;            ///< inter-ocular distance |36-45| (outer eye corners)
};

/// Mouth-open cut on mouth_open_ratio (README of ../shared/data: > 0.15 is open).
inline constexpr double kMouthOpenRatio = 0.15;

FacePoints derive_points(const Landmarks68& p);
/// Bounding box of the 68 points (pixels).
cv::Rect2f landmark_box(const Landmarks68& p);

/// Head pose indices from the points (dimensionless, no 3D model):
///  yaw_index   = 2 t - 1 where t is the nose tip (30) projected on the eye line 36 -> 45
///                (0 frontal, +-1 nose over an outer eye corner; sign: + towards image right);
///  pitch_index = nose tip (30) projected on the axis eye midpoint -> mouth centre, as a
///                fraction of that length (larger = head bent down, smaller = chin up);
///  roll_deg    = angle of the eye line 36 -> 45 against the image x axis.
struct HeadPose {
  double yaw_index = 0.0;
  double pitch_index = 0.0;
  double roll_deg = 0.0;
};
HeadPose head_pose(const Landmarks68& p);

/// Condition bins used by the report. Thresholds documented in docs/evaluation.md.
std::string_view yaw_bin(
    double yaw_index);  ///< "yaw frontal" |y|<0.2, "yaw turned" <0.5, "yaw strong"
std::string_view pitch_bin(
    double pitch_index);  ///< "pitch up" <0.42, "pitch level" <=0.58, "pitch down"
std::string_view roll_bin(
    double roll_deg);  ///< "roll level" |r|<10, "roll tilted" <25, "roll strong"

}  // namespace mealassist::eval
