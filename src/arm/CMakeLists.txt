# Arm kinematics and motion: pure library (no I/O). See docs/arm.md.
add_mealassist_library(NAME arm
  SOURCES frames.cpp kinematics.cpp servo_map.cpp arm.cpp trajectory.cpp config_json.cpp
  DEPS mealassist::common nlohmann_json::nlohmann_json)
