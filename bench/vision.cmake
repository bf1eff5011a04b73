# The thesis's detector, each step and whole, against OpenCV Haar and dlib HOG + 68 landmarks.
# Targets: whole detection <= 0.25 ms per 640x480 frame on one core, >= 100x faster than dlib.
add_mealassist_bench(NAME mealassist_bench_vision SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_vision.cpp
  LIBS mealassist::vision mealassist::io mealassist::peers ${OpenCV_LIBS})
