# The run of the robot at the edge: configuration file, the feeding loop joining the source,
# vision, observer, controller, motion and servo bus. Used by `mealassist run` and the tests.
find_package(tomlplusplus REQUIRED)
add_mealassist_library(NAME app
  SOURCES run_config.cpp feeding_run.cpp run_report.cpp
  DEPS mealassist::control mealassist::io mealassist::servo mealassist::arm mealassist::vision
       mealassist::stereo mealassist::common nlohmann_json::nlohmann_json ${OpenCV_LIBS} Threads::Threads
  PRIVATE_DEPS tomlplusplus::tomlplusplus)
