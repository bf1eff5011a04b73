# libFuzzer targets (fuzz/README.md). Configured only with -DMEALASSIST_FUZZ=ON and clang; the
# top-level CMakeLists.txt then builds every library with coverage and ASan + UBSan.
# Build only these (and the libraries they need): cmake --build build-fuzz --target fuzz_targets
find_package(tomlplusplus REQUIRED)

set(MEALASSIST_FUZZ_TARGETS "")
function(add_mealassist_fuzzer NAME)
  cmake_parse_arguments(A "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${NAME} ${NAME}.cpp ${A_SOURCES})
  target_link_libraries(${NAME} PRIVATE ${A_LIBS} mealassist_warnings)
  target_include_directories(${NAME} PRIVATE ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/src
                                             ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_options(${NAME} PRIVATE -fsanitize=fuzzer)
  set(MEALASSIST_FUZZ_TARGETS ${MEALASSIST_FUZZ_TARGETS} ${NAME} PARENT_SCOPE)
endfunction()

# The dataset readers without the rest of the eval library (it also pulls in the peers, dlib):
# compiled once, linked into the three dataset targets.
add_library(mealassist_fuzz_dataset STATIC ${PROJECT_SOURCE_DIR}/src/eval/dataset.cpp
                                           ${PROJECT_SOURCE_DIR}/src/eval/landmarks.cpp)
target_include_directories(mealassist_fuzz_dataset PRIVATE ${PROJECT_SOURCE_DIR}/include
                                                           ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(mealassist_fuzz_dataset PUBLIC mealassist::io PRIVATE mealassist_warnings)

add_mealassist_fuzzer(fuzz_image LIBS mealassist::io)
add_mealassist_fuzzer(fuzz_pts LIBS mealassist_fuzz_dataset)
add_mealassist_fuzzer(fuzz_dataset_csv LIBS mealassist_fuzz_dataset)
add_mealassist_fuzzer(fuzz_dataset_xml LIBS mealassist_fuzz_dataset)
add_mealassist_fuzzer(fuzz_calibration LIBS mealassist::io)
# The configuration reader alone (the app library also holds the feeding loop).
add_mealassist_fuzzer(fuzz_run_config SOURCES ${PROJECT_SOURCE_DIR}/src/app/run_config.cpp
  LIBS mealassist::control mealassist::servo mealassist::io mealassist::arm mealassist::stereo
       mealassist::common tomlplusplus::tomlplusplus)
add_mealassist_fuzzer(fuzz_scene LIBS mealassist::io)
add_mealassist_fuzzer(fuzz_ics LIBS mealassist::servo)
add_mealassist_fuzzer(fuzz_rcb4 LIBS mealassist::servo)
add_mealassist_fuzzer(fuzz_model LIBS mealassist::vision)

add_custom_target(fuzz_targets DEPENDS ${MEALASSIST_FUZZ_TARGETS})
