# Arm kinematics and motion speed: IK + conversion <= 1 us, one trajectory sample <= 0.2 us.
add_mealassist_bench(NAME mealassist_bench_arm SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_arm.cpp
  LIBS mealassist::arm)
