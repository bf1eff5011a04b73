add_mealassist_test(NAME eval_tests NEEDS_APP
  SOURCES test_peers.cpp test_dataset.cpp test_crop.cpp test_metrics.cpp test_evaluate.cpp test_methods.cpp test_cli.cpp test_spoon.cpp fold_test.cpp opening_trees_test.cpp leaf_basis_test.cpp
  LIBS mealassist::eval mealassist::peers mealassist::common ${OpenCV_LIBS})
# Training the face alignment (its own executable: the real run takes several seconds).
add_mealassist_test(NAME eval_train_tests NEEDS_APP SOURCES train_tests.cpp train_cli_tests.cpp model_file_test.cpp ert_dlib_test.cpp
  LIBS mealassist::eval mealassist::vision mealassist::io mealassist::common ${OpenCV_LIBS}
  PROPERTIES COST 50)
