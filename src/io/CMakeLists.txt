add_mealassist_library(NAME io SOURCES placeholder.cpp)
