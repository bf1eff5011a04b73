add_mealassist_library(NAME eval SOURCES placeholder.cpp)
