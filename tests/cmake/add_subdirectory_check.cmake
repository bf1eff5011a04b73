# cmake -DSOURCE=<project> -DWORK=<scratch dir> [-DGENERATOR=Ninja] -P add_subdirectory_check.cmake
# Writes a tiny outer project that add_subdirectory()s this one and links mealassist::common
# and mealassist::arm into a program, configures it, builds that program only (the two small
# libraries, not the whole tree) and runs it.
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}/src")
file(WRITE "${WORK}/src/CMakeLists.txt" "cmake_minimum_required(VERSION 3.20)
project(outer LANGUAGES CXX)
add_subdirectory(\"${SOURCE}\" mealassist)
if(MEALASSIST_BUILD_TESTS OR MEALASSIST_BUILD_BENCH OR MEALASSIST_INSTALL)
  message(FATAL_ERROR \"tests, benchmarks or install rules are on in a subproject\")
endif()
add_executable(outer main.cpp)
target_link_libraries(outer PRIVATE mealassist::common mealassist::arm)
")
file(WRITE "${WORK}/src/main.cpp" "#include <iostream>
#include \"mealassist/arm/arm.hpp\"
#include \"mealassist/common/args.hpp\"
int main(int argc, char** argv) {
  const mealassist::Args args(std::vector<std::string>(argv + 1, argv + argc), {}, {\"ok\"});
  std::cout << (args.has(\"ok\") ? \"outer ok\" : \"outer\") << std::endl;
  return 0;
}
")
set(gen)
if(GENERATOR)
  set(gen -G "${GENERATOR}")
endif()
execute_process(COMMAND "${CMAKE_COMMAND}" -S "${WORK}/src" -B "${WORK}/build" ${gen}
                        -DCMAKE_BUILD_TYPE=Release
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "configuring the outer project failed:\n${out}\n${err}")
endif()
execute_process(COMMAND "${CMAKE_COMMAND}" --build "${WORK}/build" --target outer -j 2
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "building the outer project failed:\n${out}\n${err}")
endif()
execute_process(COMMAND "${WORK}/build/outer" --ok RESULT_VARIABLE rc OUTPUT_VARIABLE out)
if(NOT rc EQUAL 0 OR NOT out STREQUAL "outer ok\n")
  message(FATAL_ERROR "the outer program did not run: ${rc} '${out}'")
endif()
message(STATUS "outer project built with mealassist as a subdirectory")
