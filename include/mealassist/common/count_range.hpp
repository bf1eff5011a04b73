// The servo positions (counts) the arm may be sent: one range for the arm's kinematics
// (arm::CountRange) and the servo bus's last check before a frame is written
// (servo::SafeRange), so the two cannot disagree.
#pragma once

namespace mealassist {

/// Allowed servo counts (inclusive); must lie inside the ICS travel 3500..11500. The default,
/// 4000..11000, keeps about 17 deg clear of each end of the servo's 270 deg travel.
struct CountRange {
  int min_counts = 4000;
  int max_counts = 11000;
  constexpr bool contains(int counts) const { return counts >= min_counts && counts <= max_counts; }
};

}  // namespace mealassist
