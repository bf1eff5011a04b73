add_mealassist_library(NAME servo SOURCES placeholder.cpp)
