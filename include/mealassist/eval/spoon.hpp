// A spoon and the arm that holds it, drawn across the lower half of a face: what the cameras of
// a feeding robot see while the spoon is at the mouth. Training copies carry it so that the
// lips are placed and the opening read with the spoon in view (`mealassist train --spoon`),
// and the evaluation can draw it on every held-out face (`mealassist evaluate --spoon`).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <random>
#include <string>

#include "mealassist/vision/landmarks68.hpp"

namespace mealassist::eval {

/// The face a spoon is drawn on, in the image's pixel coordinates (centres on integers).
struct SpoonFace {
  cv::Point2f mouth_left, mouth_right;  ///< the mouth corners (points 49 and 55)
  cv::Point2f mouth_centre;             ///< the mean of the 20 lip points
  cv::Point2f eyes_centre;              ///< the mean of the 12 eye points
};

/// Draws, in this order: an arm link (a thick bar with a round joint) coming from outside the
/// face, the spoon's handle, and its bowl (a filled ellipse 0.7 to 1.1 mouth widths long) under
/// the mouth, at a random place, size, angle and colour drawn from `rng`. The handle leaves
/// sideways (25 deg up to 55 deg down) on about 7 of 10 draws, downwards otherwise. The bowl's
/// edge nearest the mouth lies 0.1 to 0.6 mouth widths below the mouth's centre (along the
/// eyes-to-mouth direction): the lower lip may be partly covered, the upper lip and the mouth's
/// centre line stay in view. Nothing is drawn when the mouth is under 4 pixels wide or a point
/// is not finite. Returns whether it drew.
bool draw_spoon(cv::Mat& bgr, const SpoonFace& face, std::mt19937& rng);

/// SpoonFace from 68 points (300-W order, vision/landmarks68.hpp) of type P (x, y members).
template <class P>
SpoonFace spoon_face(const std::array<P, 68>& p) {
  namespace lm = vision::lm;
  auto mean = [&](std::size_t first, std::size_t last) {
    double x = 0, y = 0;
    for (std::size_t k = first; k <= last; ++k) x += p[k].x, y += p[k].y;
    const double n = static_cast<double>(last - first + 1);
    return cv::Point2f(static_cast<float>(x / n), static_cast<float>(y / n));
  };
  SpoonFace f;
  f.mouth_left = {static_cast<float>(p[lm::kMouthCornerLeft].x),
                  static_cast<float>(p[lm::kMouthCornerLeft].y)};
  f.mouth_right = {static_cast<float>(p[lm::kMouthCornerRight].x),
                   static_cast<float>(p[lm::kMouthCornerRight].y)};
  f.mouth_centre = mean(lm::kMouthFirst, lm::kMouthLast);
  f.eyes_centre = mean(lm::kEyeLeftFirst, lm::kEyeRightLast);
  return f;
}

/// A seed from a face's name (FNV-1a), the same on every machine: an evaluation draws the same
/// spoon on the same face in every run and for every method.
std::uint32_t spoon_seed(const std::string& name) noexcept;

}  // namespace mealassist::eval
