# Edges: files, cameras, the synthetic scene. Several owners add files here, hence the glob.
file(GLOB io_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_mealassist_library(NAME io SOURCES ${io_sources}
  DEPS mealassist::common mealassist::vision mealassist::stereo ${OpenCV_LIBS})
