// A renderer of a drawn face with exact ground truth: skin-coloured ellipse, eyes and brows,
// two dark nostrils, lips that open. Used by the demo (`mealassist detect --sample`), the
// tests, the benchmark and the synthetic stereo scene. Image pixels, image frame (x right,
// y down), BGR 8-bit.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>

namespace mealassist::io {

/// Colour in 8-bit R, G, B (stored BGR in the image).
struct Rgb8 {
  std::uint8_t r = 0, g = 0, b = 0;
};

/// What to draw. Feature proportions are fractions of the face ellipse's width / height and
/// match average anthropometry (eyes to nostrils about 0.22 of the face height).
struct SyntheticFaceParams {
  double centre_x_px = 320.0;  ///< face ellipse centre
  double centre_y_px = 240.0;
  double face_width_px = 200.0;  ///< full width of the face ellipse (height = 1.3 x width)
  double tilt_deg = 0.0;         ///< roll, positive turns clockwise on screen
  double pitch_deg = 0.0;        ///< head down (> 0) or up (< 0): features shift and flatten
  double mouth_open = 0.0;       ///< 0 = closed (a thin lip line) .. 1 = wide open
  double brightness = 1.0;  ///< lighting: multiplies every drawn colour (0.5 dim .. 1.3 bright)
  Rgb8 skin{150, 100, 70};  ///< passes the thesis's skin rule at brightness 1
  Rgb8 lips{150, 62, 62};
  Rgb8 mouth_inside{45, 15, 15};
  Rgb8 nostril{40, 22, 18};
  bool draw_eyes = true;   ///< eyes (white, dark iris) and brows
  bool draw_hair = false;  ///< dark hair cap over the top of the head
};

/// Mouth counts as open in the ground truth from this mouth_open on.
inline constexpr double kSyntheticMouthOpenFrom = 0.25;

/// Exact ground truth of one drawn face.
struct SyntheticFaceTruth {
  cv::Rect2d face_box;       ///< axis-aligned bounding box of the (tilted) face ellipse
  cv::Point2d nostril_left;  ///< image-left nostril centre
  cv::Point2d nostril_right;
  cv::Point2d nostril_centre;
  cv::Point2d mouth_centre;
  cv::Point2d eye_left;  ///< image-left pupil centre
  cv::Point2d eye_right;
  bool mouth_open = false;            ///< mouth_open >= kSyntheticMouthOpenFrom
  double mouth_inside_area_px = 0.0;  ///< area of the dark mouth interior (0 when closed)
  /// Inner-lip gap / mouth width of the drawn mouth (the dark interior's height over the
  /// lips' width, foreshortened by the pitch; 0 when closed).
  double opening_ratio = 0.0;
};

/// Draws one face onto an existing BGR image (several faces = several calls).
/// Throws mealassist::IoError when canvas is not CV_8UC3, ConfigError for a non-finite or
/// non-positive size parameter.
SyntheticFaceTruth draw_synthetic_face(cv::Mat& canvas, const SyntheticFaceParams& params);

/// A rendered image with its ground truth.
struct SyntheticFace {
  cv::Mat bgr;
  SyntheticFaceTruth truth;
};

/// Renders one face on a plain background of the given size (default 640 x 480, a grey-blue
/// wall that fails the skin rule).
SyntheticFace render_synthetic_face(const SyntheticFaceParams& params,
                                    cv::Size size = cv::Size(640, 480),
                                    Rgb8 background = Rgb8{70, 90, 120});

}  // namespace mealassist::io
