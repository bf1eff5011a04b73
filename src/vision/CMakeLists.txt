# The thesis's face / nostril / mouth detector (pure: no OpenCV, no I/O).
add_mealassist_library(NAME vision SOURCES config.cpp detector.cpp steps.cpp DEPS mealassist::common)
