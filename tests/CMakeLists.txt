find_package(GTest REQUIRED)
include(GoogleTest)

# Precompiled headers: GoogleTest and the standard headers that most tests include are parsed
# once, into mealassist_test_pch, and every test executable reuses that (REUSE_FROM) instead of
# parsing them again in each of its files (about 1 s of compiler time per file). The
# executables that link OpenCV reuse mealassist_test_pch_cv, which adds OpenCV's core, imgproc
# and imgcodecs (a larger header costs the files that need none of it more to load than it
# saves). Both hosts have the tests' flags (warnings, GoogleTest's definitions), so the
# compiler takes their headers as its own; -Winvalid-pch, under MEALASSIST_WERROR an error,
# says when it cannot. -DMEALASSIST_TEST_PCH=OFF builds each file from its own includes only.
option(MEALASSIST_TEST_PCH "Precompile the headers that the test executables share" ON)
set(mealassist_test_headers <gtest/gtest.h> <algorithm> <chrono> <cmath> <filesystem> <fstream>
    <random> <sstream> <string> <vector>)
if(MEALASSIST_TEST_PCH)
  file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/test_pch.cpp
       CONTENT "// The host of a precompiled header of the tests (tests/CMakeLists.txt): no code.\n")
  add_library(mealassist_test_pch OBJECT ${CMAKE_CURRENT_BINARY_DIR}/test_pch.cpp)
  target_link_libraries(mealassist_test_pch PRIVATE GTest::gtest mealassist_warnings)
  target_precompile_headers(mealassist_test_pch PRIVATE ${mealassist_test_headers})
  add_library(mealassist_test_pch_cv OBJECT ${CMAKE_CURRENT_BINARY_DIR}/test_pch.cpp)
  target_link_libraries(mealassist_test_pch_cv PRIVATE GTest::gtest ${OpenCV_LIBS} mealassist_warnings)
  target_precompile_headers(mealassist_test_pch_cv PRIVATE ${mealassist_test_headers}
    <opencv2/core.hpp> <opencv2/imgproc.hpp> <opencv2/imgcodecs.hpp>)
endif()

# add_mealassist_test(NAME name [NEEDS_APP] SOURCES ... LIBS ... [PROPERTIES key value ...]): one
# GoogleTest executable, its tests found by CTest; PROPERTIES are extra CTest properties for each
# test (e.g. RESOURCE_LOCK serial_timing for tests that measure time against the other tests'
# load). NEEDS_APP: the tests run the mealassist binary, so it is built first. Only the
# executables of end-to-end tests (*_cli_tests, integration, eval, app) have it: the module
# tests (vision, stereo, arm, servo, control, io, common) build without the app.
#
# COST orders `ctest -j`: a test of higher cost starts earlier. A fresh build tree (CI's clean
# clone) has no Testing/Temporary/CTestCostData.txt; without costs ctest starts the tests in
# the order they are declared, and the end-to-end tests serialised by RESOURCE_LOCK run_timing
# (about a third of all test time) came last, one at a time, beside an idle core. They have
# COST 100: they start first and run one after another beside all the rest. The long training
# tests and the outer-project build have COST 50, every other test none (0). A COST that is
# set also wins over the times that an existing build tree remembers.
function(add_mealassist_test)
  cmake_parse_arguments(A "NEEDS_APP" "NAME" "SOURCES;LIBS;PROPERTIES" ${ARGN})
  add_executable(${A_NAME} ${A_SOURCES})
  target_link_libraries(${A_NAME} PRIVATE ${A_LIBS} GTest::gtest GTest::gmock GTest::gtest_main mealassist_warnings)
  target_include_directories(${A_NAME} PRIVATE ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(${A_NAME} PRIVATE
    MEALASSIST_SHARED_DATA="${MEALASSIST_SHARED_DATA}"
    MEALASSIST_OPENCV_SAMPLES="${MEALASSIST_OPENCV_SAMPLES}"
    MEALASSIST_HAAR_CASCADE="${MEALASSIST_HAAR_CASCADE}"
    MEALASSIST_DLIB_SHAPE_MODEL="${MEALASSIST_DLIB_SHAPE_MODEL}"
    MEALASSIST_BINARY="$<TARGET_FILE:mealassist>")
  if(A_NEEDS_APP)
    add_dependencies(${A_NAME} mealassist)
  endif()
  if(MEALASSIST_TEST_PCH)
    if(A_LIBS MATCHES "opencv_")
      target_precompile_headers(${A_NAME} REUSE_FROM mealassist_test_pch_cv)
    else()
      target_precompile_headers(${A_NAME} REUSE_FROM mealassist_test_pch)
    endif()
  endif()
  gtest_discover_tests(${A_NAME} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 ${A_PROPERTIES})
endfunction()

foreach(dir common vision stereo arm control io servo eval integration web app cmake)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# The module tests must build without the app: none of them may wait for the mealassist
# binary (NEEDS_APP) — checked here, at configure time.
foreach(t vision_tests vision_alloc_tests vision_align_tests stereo_tests stereo_io_tests arm_tests
          servo_tests control_tests control_motion_tests control_alloc_tests common_tests
          io_image_tests io_scene_tests)
  if(TARGET ${t})
    get_target_property(deps ${t} MANUALLY_ADDED_DEPENDENCIES)
    if(deps AND "mealassist" IN_LIST deps)
      message(FATAL_ERROR "${t} depends on the mealassist binary: move its CLI tests to a "
                          "*_cli_tests executable with NEEDS_APP")
    endif()
  endif()
endforeach()
