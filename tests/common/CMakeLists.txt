add_mealassist_test(NAME common_tests NEEDS_APP SOURCES args_test.cpp cli_test.cpp text_test.cpp LIBS mealassist::common)
