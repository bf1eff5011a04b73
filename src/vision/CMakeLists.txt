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
