add_mealassist_test(NAME arm_tests
  SOURCES kinematics_test.cpp servo_map_test.cpp arm_test.cpp trajectory_test.cpp line_test.cpp replan_test.cpp config_json_test.cpp
  LIBS mealassist::arm)
