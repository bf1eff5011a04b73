# End to end: `mealassist run` on the synthetic scene with the simulated servo board; the tests
# read the run's JSON summary and event log, as a user's tools would.
add_mealassist_test(NAME integration_tests NEEDS_APP
  SOURCES run_test.cpp run_config_test.cpp recording_test.cpp report_test.cpp
  LIBS mealassist::app mealassist::io nlohmann_json::nlohmann_json ${OpenCV_LIBS}
  PROPERTIES RESOURCE_LOCK run_timing COST 100)
target_compile_definitions(integration_tests PRIVATE MEALASSIST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# A short soak: `mealassist run` on two minutes of the random soak scene (io/scene.hpp).
add_mealassist_test(NAME integration_soak NEEDS_APP
  SOURCES soak_test.cpp
  LIBS mealassist::io nlohmann_json::nlohmann_json
  PROPERTIES RESOURCE_LOCK run_timing COST 100)
