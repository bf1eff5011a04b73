add_mealassist_library(NAME peers SOURCES placeholder.cpp)
