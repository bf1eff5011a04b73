// ArmConfig and MotionLimits <-> JSON (pure: parses a JSON value, reads no file). The keys
// mirror the struct fields, units in the names:
//   {"links": {"l1_mm": 69, "l2_mm": 66, "l3_mm": 85},
//    "camera_to_arm": {"rotation": [9 numbers, row-major], "translation_mm": [3]},
//    "plane_tolerance_mm": 10, "elbow": "positive_theta2" | "negative_theta2",
//    "joint_limits": [{"min_rad": 0, "max_rad": 3.14159}, {..}, {..}],
//    "servos": [{"sign": -1, "theta_at_centre_rad": 1.5708, "centre_counts": 7500,
//                "counts_per_rad": 1697.65}, {..}, {..}],
//    "safe_counts": {"min_counts": 4000, "max_counts": 11000}}
//   motion: {"max_velocity_rad_s": [3], "max_acceleration_rad_s2": [3], "min_duration_s": 0.8,
//            "rate_hz": 50}
// A missing key keeps the base value; an unknown key, a wrong type or size, or a value that
// fails validate() throws mealassist::ConfigError naming the key (e.g. "arm.servos[1].sign").
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>

#include "mealassist/arm/arm.hpp"
#include "mealassist/arm/trajectory.hpp"

namespace mealassist::arm {

ArmConfig arm_config_from_json(const nlohmann::json& j, const ArmConfig& base = ArmConfig{},
                               const std::string& where = "arm");
MotionLimits motion_limits_from_json(const nlohmann::json& j,
                                     const MotionLimits& base = MotionLimits{},
                                     const std::string& where = "motion");
nlohmann::json to_json(const ArmConfig& config);
nlohmann::json to_json(const MotionLimits& limits);

}  // namespace mealassist::arm
