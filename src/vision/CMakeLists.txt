# The thesis's face / nostril / mouth detector and the learned alignment of the default preset
# (pure: no OpenCV, no I/O; the alignment model is linked in as bytes).
add_mealassist_library(NAME vision SOURCES config.cpp detector.cpp steps.cpp align.cpp
                       align_builtin.cpp ert.cpp DEPS mealassist::common)
set(MEALASSIST_ALIGN_MODEL_FILE ${CMAKE_CURRENT_SOURCE_DIR}/models/face_align.bin)
if(EXISTS ${MEALASSIST_ALIGN_MODEL_FILE})
  target_compile_definitions(mealassist_vision PRIVATE
                             MEALASSIST_ALIGN_MODEL="${MEALASSIST_ALIGN_MODEL_FILE}")
  set_source_files_properties(align_builtin.cpp PROPERTIES OBJECT_DEPENDS
                              ${MEALASSIST_ALIGN_MODEL_FILE})
else()
  message(WARNING "no ${MEALASSIST_ALIGN_MODEL_FILE}: the default preset's alignment is missing")
endif()
# The AVX2 + FMA clones of the hot loops (align.cpp, ert.cpp) compute what the plain code
# computes, bit for bit: no fused multiply-adds the plain code does not do.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(mealassist_vision PRIVATE -ffp-contract=off)
endif()
