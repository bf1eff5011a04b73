add_mealassist_library(NAME stereo SOURCES placeholder.cpp)
