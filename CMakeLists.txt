cmake_minimum_required(VERSION 3.20)
project(mealassist VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Built on its own, or as a part of another project (add_subdirectory: every path here is
# PROJECT_SOURCE_DIR / PROJECT_BINARY_DIR, never CMAKE_SOURCE_DIR). Tests, benchmarks and the
# install rules default on only on its own.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(MEALASSIST_TOP_LEVEL ON)
else()
  set(MEALASSIST_TOP_LEVEL OFF)
endif()
if(MEALASSIST_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(MEALASSIST_BUILD_TESTS "Build the unit and integration tests" ${MEALASSIST_TOP_LEVEL})
option(MEALASSIST_BUILD_BENCH "Build the Google Benchmark programs" ${MEALASSIST_TOP_LEVEL})
option(MEALASSIST_INSTALL "Add the install rules (cmake --install)" ${MEALASSIST_TOP_LEVEL})
option(MEALASSIST_WERROR "Treat warnings as errors" OFF)
option(MEALASSIST_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MEALASSIST_FUZZ "Build the libFuzzer targets in fuzz/ (clang; everything with coverage, ASan, UBSan)" OFF)

# Warnings for our own targets only (third-party headers come in as SYSTEM).
add_library(mealassist_warnings INTERFACE)
target_compile_options(mealassist_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  -Wno-sign-conversion $<$<BOOL:${MEALASSIST_WERROR}>:-Werror>)
if(MEALASSIST_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

if(MEALASSIST_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "MEALASSIST_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fsanitize=float-cast-overflow
                      -fno-sanitize-recover=undefined,float-cast-overflow -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined -fsanitize=float-cast-overflow)
endif()

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d objdetect)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

# Where the project finds system data at run time (compiled in as defaults, overridable by flags).
set(MEALASSIST_HAAR_CASCADE "/usr/share/opencv4/haarcascades/haarcascade_frontalface_default.xml")
set(MEALASSIST_DLIB_SHAPE_MODEL "/usr/share/dlib/shape_predictor_68_face_landmarks.dat")
set(MEALASSIST_OPENCV_SAMPLES "/usr/share/doc/opencv-doc/examples/data")
# ../shared/data beside the project root (absent on some machines: tests then skip).
get_filename_component(MEALASSIST_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)

# Helper: add_mealassist_library(NAME name SOURCES ... DEPS ...) -> target mealassist_<name>,
# alias mealassist::<name>, public headers under include/.
function(add_mealassist_library)
  cmake_parse_arguments(A "" "NAME" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(mealassist_${A_NAME} STATIC ${A_SOURCES})
  add_library(mealassist::${A_NAME} ALIAS mealassist_${A_NAME})
  target_include_directories(mealassist_${A_NAME} PUBLIC ${PROJECT_SOURCE_DIR}/include
                                                 PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(mealassist_${A_NAME} PUBLIC ${A_DEPS} PRIVATE mealassist_warnings ${A_PRIVATE_DEPS})
  # The public headers are C++20: a project that links a library gets C++20 too.
  target_compile_features(mealassist_${A_NAME} PUBLIC cxx_std_20)
endfunction()

# Core (pure: values in, values out; no files, devices, clocks or threads).
add_subdirectory(src/common)
add_subdirectory(src/vision)
add_subdirectory(src/stereo)
add_subdirectory(src/arm)
add_subdirectory(src/control)
# Edges (files, devices, serial, peers, evaluation).
add_subdirectory(src/io)
add_subdirectory(src/servo)
add_subdirectory(src/peers)
add_subdirectory(src/eval)
add_subdirectory(src/app)
add_subdirectory(src/web)
# The command.
add_subdirectory(apps/mealassist)

# cmake --install BUILD [--prefix DIR]: the command, the udev rule for the KONDO adapter, the
# default run configuration (a reference: `run --config` takes only the keys that change) and
# the documentation. The udev rule goes to PREFIX/lib/udev/rules.d (udev reads
# /usr/lib/udev/rules.d: use --prefix /usr, or -DMEALASSIST_UDEV_RULES_DIR=/etc/udev/rules.d).
if(MEALASSIST_INSTALL)
  include(GNUInstallDirs)
  set(MEALASSIST_UDEV_RULES_DIR "lib/udev/rules.d" CACHE STRING
      "Where cmake --install puts the udev rule (relative to the prefix, or absolute)")
  install(TARGETS mealassist RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(FILES packaging/udev/99-mealassist-kondo.rules DESTINATION ${MEALASSIST_UDEV_RULES_DIR})
  install(FILES config/mealassist.toml DESTINATION ${CMAKE_INSTALL_DATADIR}/mealassist)
  install(FILES README.md CHANGELOG.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
  install(DIRECTORY docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs)
endif()

if(MEALASSIST_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MEALASSIST_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(MEALASSIST_FUZZ)
  add_subdirectory(fuzz)
endif()
