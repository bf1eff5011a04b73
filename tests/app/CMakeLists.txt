# The mealassist command's own behaviour end to end: --version, help of every subcommand,
# refused options (--limit 0, alignment fields with the thesis preset), calibration messages,
# detect's JSON record.
add_mealassist_test(NAME app_cli_tests NEEDS_APP
  SOURCES cli_app_test.cpp
  LIBS nlohmann_json::nlohmann_json ${OpenCV_LIBS})
target_compile_definitions(app_cli_tests PRIVATE
  MEALASSIST_PROJECT_VERSION="${PROJECT_VERSION}")
