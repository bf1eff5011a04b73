# Stereo module: pure maths (models, calibration fit, simulation), the calibration file and
# image-pair edge code, the real OpenCV sample pairs, and the calibrate / measure CLI.
add_mealassist_test(NAME stereo_tests
  SOURCES model_test.cpp calibration_test.cpp experiment_test.cpp
  LIBS mealassist::stereo)
add_mealassist_test(NAME stereo_io_tests
  SOURCES calib_file_test.cpp real_pairs_test.cpp
  LIBS mealassist::stereo mealassist::io ${OpenCV_LIBS})
# `mealassist calibrate` / `measure` end to end: its own executable (stereo_io_tests never
# wait for the app).
add_mealassist_test(NAME stereo_cli_tests NEEDS_APP
  SOURCES cli_test.cpp
  LIBS mealassist::stereo mealassist::io ${OpenCV_LIBS})
