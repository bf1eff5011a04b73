# Peers: the detectors a user would pick instead (OpenCV Haar cascade, dlib HOG + 68 landmarks).
# Debian libdlib-dev ships dlibConfig.cmake (target dlib::dlib, links BLAS/LAPACK).
find_package(dlib REQUIRED)
add_mealassist_library(NAME peers SOURCES haar_face_detector.cpp dlib_face_landmarker.cpp
  DEPS ${OpenCV_LIBS}
  PRIVATE_DEPS mealassist::common mealassist::io dlib::dlib)
