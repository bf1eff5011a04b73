# Edges: files, cameras, the synthetic scene. Several owners add files here, hence the glob.
file(GLOB io_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)

# The scene scripts scenes/*.scene, built into the program as text (io/scene.hpp,
# builtin_scene_script): a script's name is its file name without ".scene". Editing or adding
# a script re-runs this step.
file(GLOB scene_scripts CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scenes/*.scene)
list(SORT scene_scripts)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${scene_scripts})
set(scene_delimiter "mealassist_scene")
set(scene_entries "")
set(scene_count 0)
foreach(script IN LISTS scene_scripts)
  get_filename_component(scene_name "${script}" NAME_WE)
  file(READ "${script}" scene_text)
  string(FIND "${scene_text}" ")${scene_delimiter}\"" clash)
  if(NOT clash EQUAL -1)
    message(FATAL_ERROR "${script}: contains the text )${scene_delimiter}\" and cannot be embedded")
  endif()
  string(APPEND scene_entries
    "    {\"${scene_name}\", R\"${scene_delimiter}(${scene_text})${scene_delimiter}\"},\n")
  math(EXPR scene_count "${scene_count} + 1")
endforeach()
if(scene_count EQUAL 0)
  set(scene_entries "    {nullptr, nullptr},\n")
endif()
set(builtin_scenes_cpp ${CMAKE_CURRENT_BINARY_DIR}/builtin_scenes.cpp)
file(WRITE ${builtin_scenes_cpp}.in
  "// Generated from scenes/*.scene by src/io/CMakeLists.txt: do not edit.\n"
  "#include <cstddef>\n\n"
  "namespace mealassist::io::detail {\n\n"
  "struct BuiltinSceneText {\n  const char* name;\n  const char* text;\n};\n"
  "extern const BuiltinSceneText kBuiltinScenes[];\n"
  "extern const std::size_t kBuiltinSceneCount;\n\n"
  "const BuiltinSceneText kBuiltinScenes[] = {\n${scene_entries}};\n"
  "const std::size_t kBuiltinSceneCount = ${scene_count};\n\n"
  "}  // namespace mealassist::io::detail\n")
configure_file(${builtin_scenes_cpp}.in ${builtin_scenes_cpp} COPYONLY)

add_mealassist_library(NAME io SOURCES ${io_sources} ${builtin_scenes_cpp}
  DEPS mealassist::common mealassist::vision mealassist::stereo ${OpenCV_LIBS} nlohmann_json::nlohmann_json Threads::Threads)
