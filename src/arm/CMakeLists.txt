add_mealassist_library(NAME arm SOURCES placeholder.cpp)
