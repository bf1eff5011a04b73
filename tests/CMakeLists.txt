find_package(GTest REQUIRED)
include(GoogleTest)

# add_mealassist_test(NAME name [NEEDS_APP] SOURCES ... LIBS ... [PROPERTIES key value ...]): one
# GoogleTest executable, its tests found by CTest; PROPERTIES are extra CTest properties for each
# test (e.g. RESOURCE_LOCK serial_timing for tests that measure time against the other tests'
# load). NEEDS_APP: the tests run the mealassist binary, so it is built first. Only the
# executables of end-to-end tests (*_cli_tests, integration, eval, app) have it: the module
# tests (vision, stereo, arm, servo, control, io, common) build without the app.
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
