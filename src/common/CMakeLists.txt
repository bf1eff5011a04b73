add_mealassist_library(NAME common SOURCES args.cpp text.cpp)
