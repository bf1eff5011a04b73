// The points of the 68-point face markup of iBUG 300-W (Sagonas et al., "300 Faces in-the-Wild
// Challenge", 2013; the markup of the 300-W, HELEN, LFPW and AFW .pts files and of dlib's
// shape predictor), by index into a vision::Shape68: 0-based (the markup's figure numbers the
// points 1..68). Left and right are as seen in the image, as in vision::ShapePoints (the eye
// on the image's left, points 36..41, is the subject's right eye).
#pragma once

#include <array>
#include <cstddef>

namespace mealassist::vision::lm {

// The nose: the bridge 27..30 down to the tip, then the lower edge 31..35 from left to right.
inline constexpr std::size_t kNoseFirst = 27;  ///< the top of the bridge
inline constexpr std::size_t kNoseTip = 30;
inline constexpr std::size_t kNostrilLeftA = 31;   ///< the left nostril's outer point
inline constexpr std::size_t kNostrilLeftB = 32;   ///< the left nostril's inner point
inline constexpr std::size_t kNostrilRightA = 34;  ///< the right nostril's inner point
inline constexpr std::size_t kNostrilRightB = 35;  ///< the right nostril's outer point
inline constexpr std::size_t kNoseLast = 35;

// The eyes, six points each, clockwise from the outer corner of the left one and the inner
// corner of the right one.
inline constexpr std::size_t kEyeLeftFirst = 36;
inline constexpr std::size_t kEyeLeftOuter = 36;  ///< the left eye's outer corner
inline constexpr std::size_t kEyeLeftLast = 41;
inline constexpr std::size_t kEyeRightFirst = 42;
inline constexpr std::size_t kEyeRightOuter = 45;  ///< the right eye's outer corner
inline constexpr std::size_t kEyeRightLast = 47;

// The mouth: the outer lip line 48..59 clockwise from the left corner, then the inner one
// 60..67 clockwise from its left corner.
inline constexpr std::size_t kMouthFirst = 48;
inline constexpr std::size_t kMouthCornerLeft = 48;
inline constexpr std::size_t kMouthCornerRight = 54;
inline constexpr std::size_t kOuterLipLast = 59;
inline constexpr std::size_t kInnerLipFirst = 60;
inline constexpr std::size_t kInnerUpperLeft = 61;  ///< the upper inner lip, left to right
inline constexpr std::size_t kInnerUpperMid = 62;
inline constexpr std::size_t kInnerUpperRight = 63;
inline constexpr std::size_t kInnerLowerRight = 65;  ///< the lower inner lip, right to left
inline constexpr std::size_t kInnerLowerMid = 66;
inline constexpr std::size_t kInnerLowerLeft = 67;
inline constexpr std::size_t kMouthLast = 67;
/// The three inner-lip pairs across the mouth (upper, lower), left to right: the inner-lip gap
/// is the mean of their distances.
inline constexpr std::array<std::array<std::size_t, 2>, 3> kInnerLipPairs = {
    {{kInnerUpperLeft, kInnerLowerLeft},
     {kInnerUpperMid, kInnerLowerMid},
     {kInnerUpperRight, kInnerLowerRight}}};

}  // namespace mealassist::vision::lm
