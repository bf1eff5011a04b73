add_mealassist_test(NAME common_tests SOURCES args_test.cpp text_test.cpp LIBS mealassist::common)
add_mealassist_test(NAME common_cli_tests NEEDS_APP SOURCES cli_test.cpp LIBS mealassist::common)
add_mealassist_test(NAME docs_wording_tests SOURCES docs_wording_test.cpp)
target_compile_definitions(docs_wording_tests PRIVATE MEALASSIST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# No function over 100 lines in src/, apps/, include/ without a "// long function: <reason>"
# comment at its top (scripts/function_length.py, also run by scripts/lint.sh), and the
# checker itself on made-up code.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME function_length
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/function_length.py)
  add_test(NAME function_length_self_test
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/function_length.py --self-test)
  # The rule scorer of docs/evaluation.md on made-up faces.
  add_test(NAME opening_rules_self_test
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/opening_rules.py --self-test)
  set_tests_properties(function_length function_length_self_test opening_rules_self_test
    PROPERTIES TIMEOUT 60)
else()
  message(STATUS "python3 not found: the function length check is left out of the tests")
endif()
