# io module tests (several owners add executables here).
add_mealassist_test(NAME io_image_tests SOURCES synthetic_face_test.cpp image_file_test.cpp checked_file_test.cpp
  LIBS mealassist::io ${OpenCV_LIBS})
add_mealassist_test(NAME io_scene_tests SOURCES scene_test.cpp
  LIBS mealassist::io ${OpenCV_LIBS})
add_mealassist_test(NAME io_recording_tests SOURCES recording_test.cpp
  LIBS mealassist::io ${OpenCV_LIBS})
