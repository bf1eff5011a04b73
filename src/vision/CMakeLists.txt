add_mealassist_library(NAME vision SOURCES placeholder.cpp)
