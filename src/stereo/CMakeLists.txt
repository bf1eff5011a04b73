# Stereo geometry (pure): camera model, angle and pinhole triangulation, calibration maths
# (cv::stereoCalibrate on values, no files), the simulated accuracy experiment.
add_mealassist_library(NAME stereo
  SOURCES camera.cpp calibration.cpp model.cpp experiment.cpp
  DEPS mealassist::common opencv_core opencv_calib3d)
