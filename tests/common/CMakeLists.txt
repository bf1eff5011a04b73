add_mealassist_test(NAME common_tests NEEDS_APP SOURCES args_test.cpp cli_test.cpp text_test.cpp LIBS mealassist::common)
add_mealassist_test(NAME docs_wording_tests SOURCES docs_wording_test.cpp)
target_compile_definitions(docs_wording_tests PRIVATE MEALASSIST_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
