add_executable(mealassist main.cpp cmd_run.cpp cmd_replay.cpp detector_settings.cpp cmd_detect.cpp cmd_evaluate.cpp cmd_calibrate.cpp cmd_measure.cpp cmd_servo.cpp cmd_train.cpp)
target_link_libraries(mealassist PRIVATE mealassist::common mealassist::vision mealassist::stereo
  mealassist::arm mealassist::io mealassist::servo mealassist::peers mealassist::eval mealassist::app mealassist::web
  ${OpenCV_LIBS} nlohmann_json::nlohmann_json mealassist_warnings)
target_compile_definitions(mealassist PRIVATE
  MEALASSIST_HAAR_CASCADE="${MEALASSIST_HAAR_CASCADE}"
  MEALASSIST_DLIB_SHAPE_MODEL="${MEALASSIST_DLIB_SHAPE_MODEL}"
  MEALASSIST_OPENCV_SAMPLES="${MEALASSIST_OPENCV_SAMPLES}"
  MEALASSIST_SHARED_DATA="${MEALASSIST_SHARED_DATA}")
# The version (`mealassist --version`): the project's, plus `git describe` of the source tree
# at configure time when it is a git checkout (re-run cmake to refresh it).
set(MEALASSIST_GIT_DESCRIBE "")
find_package(Git QUIET)
if(GIT_FOUND AND EXISTS "${PROJECT_SOURCE_DIR}/.git")
  execute_process(COMMAND "${GIT_EXECUTABLE}" describe --always --dirty --tags
                  WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}"
                  OUTPUT_VARIABLE MEALASSIST_GIT_DESCRIBE OUTPUT_STRIP_TRAILING_WHITESPACE
                  RESULT_VARIABLE git_describe_result ERROR_QUIET)
  if(NOT git_describe_result EQUAL 0)
    set(MEALASSIST_GIT_DESCRIBE "")
  endif()
endif()
set(MEALASSIST_VERSION_TEXT "${PROJECT_VERSION}")
if(MEALASSIST_GIT_DESCRIBE)
  string(APPEND MEALASSIST_VERSION_TEXT " (${MEALASSIST_GIT_DESCRIBE})")
endif()
configure_file(version.hpp.in "${CMAKE_CURRENT_BINARY_DIR}/generated/version.hpp" @ONLY)
target_include_directories(mealassist PRIVATE "${CMAKE_CURRENT_BINARY_DIR}/generated")

# The binary sits at build/mealassist so the README commands stay short.
set_target_properties(mealassist PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
