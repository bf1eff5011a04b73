add_mealassist_test(NAME eval_tests
  SOURCES test_peers.cpp
  LIBS mealassist::peers mealassist::common ${OpenCV_LIBS})
