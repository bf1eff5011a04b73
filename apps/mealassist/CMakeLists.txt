add_executable(mealassist main.cpp cmd_run.cpp cmd_replay.cpp detector_settings.cpp cmd_detect.cpp cmd_evaluate.cpp cmd_calibrate.cpp cmd_measure.cpp cmd_servo.cpp cmd_train.cpp)
target_link_libraries(mealassist PRIVATE mealassist::common mealassist::vision mealassist::stereo
  mealassist::arm mealassist::io mealassist::servo mealassist::peers mealassist::eval mealassist::app mealassist::web
  ${OpenCV_LIBS} nlohmann_json::nlohmann_json mealassist_warnings)
target_compile_definitions(mealassist PRIVATE
  MEALASSIST_HAAR_CASCADE="${MEALASSIST_HAAR_CASCADE}"
  MEALASSIST_DLIB_SHAPE_MODEL="${MEALASSIST_DLIB_SHAPE_MODEL}"
  MEALASSIST_OPENCV_SAMPLES="${MEALASSIST_OPENCV_SAMPLES}"
  MEALASSIST_SHARED_DATA="${MEALASSIST_SHARED_DATA}")
# The binary sits at build/mealassist so the README commands stay short.
set_target_properties(mealassist PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
