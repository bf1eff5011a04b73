# Evaluation on labelled real faces (an edge: reads files, writes the report).
add_mealassist_library(NAME eval
  SOURCES landmarks.cpp dataset.cpp crop.cpp metrics.cpp methods.cpp evaluate.cpp progress.cpp report.cpp spoon.cpp opening_trees.cpp leaf_basis.cpp train.cpp
  DEPS mealassist::common mealassist::vision mealassist::io mealassist::peers ${OpenCV_LIBS})
