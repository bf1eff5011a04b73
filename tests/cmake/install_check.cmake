# cmake -DBUILD=<built tree> -DPREFIX=<scratch prefix> -P install_check.cmake
# `cmake --install` of the built tree into PREFIX, then checks that the command (which runs),
# the udev rule, the default configuration and the docs are there.
file(REMOVE_RECURSE "${PREFIX}")
execute_process(COMMAND "${CMAKE_COMMAND}" --install "${BUILD}" --prefix "${PREFIX}"
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install failed:\n${out}\n${err}")
endif()
foreach(f bin/mealassist lib/udev/rules.d/99-mealassist-kondo.rules
          share/mealassist/mealassist.toml share/doc/mealassist/README.md
          share/doc/mealassist/CHANGELOG.md share/doc/mealassist/docs/hardware.md)
  if(NOT EXISTS "${PREFIX}/${f}")
    message(FATAL_ERROR "cmake --install did not install ${f}:\n${out}")
  endif()
endforeach()
execute_process(COMMAND "${PREFIX}/bin/mealassist" --version RESULT_VARIABLE rc OUTPUT_VARIABLE v)
if(NOT rc EQUAL 0 OR NOT v MATCHES "^mealassist [0-9]")
  message(FATAL_ERROR "the installed mealassist --version gave ${rc}: '${v}'")
endif()
message(STATUS "installed: ${v}")
