# The dashboard: its unit tests (token, assets, API, the loop never waiting on browsers) and
# the real-browser test (headless Chromium via playwright-core, on `mealassist run --ui`).
add_mealassist_test(NAME web_tests
  SOURCES dashboard_test.cpp
  LIBS mealassist::web mealassist::app nlohmann_json::nlohmann_json PkgConfig::HTTPLIB ${OpenCV_LIBS})

# Needs node; skips (exit 77, with the reason) without Chromium or playwright-core (npm ci in
# the project root, done by scripts/setup.sh). Real time: it runs the synthetic meal for ~15 s.
find_program(NODE_EXECUTABLE NAMES node nodejs)
if(NODE_EXECUTABLE)
  add_test(NAME web_dashboard_browser
    COMMAND ${NODE_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/dashboard.spec.mjs $<TARGET_FILE:mealassist>
            ${CMAKE_CURRENT_BINARY_DIR}/browser_run
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(web_dashboard_browser PROPERTIES TIMEOUT 180 SKIP_RETURN_CODE 77
    RESOURCE_LOCK run_timing COST 100 ENVIRONMENT "NODE_PATH=${PROJECT_SOURCE_DIR}/node_modules")
else()
  message(STATUS "node not found: the dashboard's browser test is left out")
endif()
