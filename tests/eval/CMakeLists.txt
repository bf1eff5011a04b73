add_mealassist_test(NAME eval_tests
  SOURCES test_peers.cpp test_dataset.cpp test_crop.cpp test_metrics.cpp test_evaluate.cpp test_cli.cpp
  LIBS mealassist::eval mealassist::peers mealassist::common ${OpenCV_LIBS})
