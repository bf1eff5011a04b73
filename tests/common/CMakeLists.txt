add_mealassist_test(NAME common_tests SOURCES args_test.cpp text_test.cpp LIBS mealassist::common)
add_mealassist_test(NAME common_cli_tests NEEDS_APP SOURCES cli_test.cpp LIBS mealassist::common)
add_mealassist_test(NAME docs_wording_tests SOURCES docs_wording_test.cpp)
target_compile_definitions(docs_wording_tests PRIVATE MEALASSIST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
