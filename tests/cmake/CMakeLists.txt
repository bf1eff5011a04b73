# The build itself: the project as a part of another one (add_subdirectory), and
# `cmake --install` of this build into a scratch prefix.
add_test(NAME cmake_add_subdirectory
  COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}/outer
          -DGENERATOR=${CMAKE_GENERATOR} -P ${CMAKE_CURRENT_SOURCE_DIR}/add_subdirectory_check.cmake)
set_tests_properties(cmake_add_subdirectory PROPERTIES TIMEOUT 300 COST 50)
add_test(NAME cmake_install
  COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR} -DPREFIX=${CMAKE_CURRENT_BINARY_DIR}/prefix
          -P ${CMAKE_CURRENT_SOURCE_DIR}/install_check.cmake)
set_tests_properties(cmake_install PROPERTIES TIMEOUT 120)
