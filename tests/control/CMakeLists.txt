add_mealassist_test(NAME control_tests
  SOURCES controller_test.cpp
  LIBS mealassist::control)
target_compile_definitions(control_tests PRIVATE MEALASSIST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_mealassist_test(NAME control_motion_tests
  SOURCES motion_observer_test.cpp
  LIBS mealassist::control)
add_mealassist_test(NAME control_alloc_tests
  SOURCES loop_alloc_test.cpp
  LIBS mealassist::app mealassist::control mealassist::io mealassist::vision ${OpenCV_LIBS})
