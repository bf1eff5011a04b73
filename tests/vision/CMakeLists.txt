add_mealassist_test(NAME vision_tests
  SOURCES steps_test.cpp detector_test.cpp real_data_test.cpp robust_test.cpp
  LIBS mealassist::vision mealassist::io ${OpenCV_LIBS} nlohmann_json::nlohmann_json)
# `mealassist detect` end to end: its own executable, so vision_tests never wait for the app.
add_mealassist_test(NAME vision_cli_tests NEEDS_APP
  SOURCES cli_detect_test.cpp
  LIBS mealassist::vision mealassist::io ${OpenCV_LIBS} nlohmann_json::nlohmann_json)
# Its own executable: it replaces the global operator new / delete.
add_mealassist_test(NAME vision_alloc_tests SOURCES alloc_test.cpp
  LIBS mealassist::vision mealassist::io ${OpenCV_LIBS})
# The learned face alignment (model format, descriptor) and the default preset that runs it.
add_mealassist_test(NAME vision_align_tests SOURCES align_tests.cpp ert_tests.cpp track_test.cpp
  LIBS mealassist::vision mealassist::io ${OpenCV_LIBS})
