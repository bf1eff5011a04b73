# RESOURCE_LOCK: the servo tests talk to simulated boards through pseudo-terminals and wait on
# reply timeouts; CTest never runs two of them at the same time.
add_mealassist_test(NAME servo_tests
  SOURCES ics_protocol_test.cpp rcb4_protocol_test.cpp sim_device_test.cpp bus_sim_test.cpp
  LIBS mealassist::servo
  PROPERTIES RESOURCE_LOCK servo_timing)
# `mealassist servo` end to end: its own executable, so servo_tests never wait for the app.
add_mealassist_test(NAME servo_cli_tests NEEDS_APP
  SOURCES cli_servo_test.cpp
  LIBS mealassist::servo
  PROPERTIES RESOURCE_LOCK servo_timing)
