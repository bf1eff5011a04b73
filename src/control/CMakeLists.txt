# The feeding controller, its motion executor and the stereo observer: pure library (no I/O,
# time is a parameter). See docs/controller.md.
add_mealassist_library(NAME control
  SOURCES controller.cpp motion.cpp observer.cpp
  DEPS mealassist::arm mealassist::vision mealassist::stereo mealassist::common)
