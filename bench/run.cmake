# The feeding loop's compute path: frame pair -> both detections -> observer -> controller ->
# motion -> servo counts (target: <= 1 ms median on one core).
add_mealassist_bench(NAME mealassist_bench_run SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_run.cpp
  LIBS mealassist::app mealassist::control mealassist::io mealassist::vision ${OpenCV_LIBS})
