find_package(benchmark REQUIRED)
# Each module adds its own benchmark program here (bench_<module>.cpp -> mealassist_bench_<module>).
function(add_mealassist_bench)
  cmake_parse_arguments(A "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${A_NAME} ${A_SOURCES})
  target_link_libraries(${A_NAME} PRIVATE ${A_LIBS} benchmark::benchmark mealassist_warnings)
  target_include_directories(${A_NAME} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_compile_definitions(${A_NAME} PRIVATE
    MEALASSIST_SHARED_DATA="${MEALASSIST_SHARED_DATA}"
    MEALASSIST_HAAR_CASCADE="${MEALASSIST_HAAR_CASCADE}"
    MEALASSIST_DLIB_SHAPE_MODEL="${MEALASSIST_DLIB_SHAPE_MODEL}"
    MEALASSIST_OPENCV_SAMPLES="${MEALASSIST_OPENCV_SAMPLES}")
endfunction()
file(GLOB bench_cmake_parts ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(part ${bench_cmake_parts})
  include(${part})
endforeach()
