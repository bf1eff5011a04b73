add_mealassist_bench(NAME mealassist_bench_stereo SOURCES bench_stereo.cpp LIBS mealassist::stereo)
