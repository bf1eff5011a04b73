# The caregiver's dashboard: an HTTP server (cpp-httplib) on its own threads, fed by the
# feeding loop through app::RunView, serving the page in web/ from inside the binary.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)

# web/*.html|js|css, built into the program as bytes (web/access.hpp, find_asset): an asset's
# name is its file name. Editing or adding one re-runs this step. Bytes, not text, so any
# content embeds unchanged.
file(GLOB web_files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/web/*.html ${PROJECT_SOURCE_DIR}/web/*.js
     ${PROJECT_SOURCE_DIR}/web/*.css)
list(SORT web_files)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${web_files})
set(web_arrays "")
set(web_entries "")
set(web_count 0)
foreach(f IN LISTS web_files)
  get_filename_component(name "${f}" NAME)
  get_filename_component(ext "${f}" LAST_EXT)
  if(ext STREQUAL ".html")
    set(type "text/html; charset=utf-8")
  elseif(ext STREQUAL ".js")
    set(type "text/javascript; charset=utf-8")
  else()
    set(type "text/css; charset=utf-8")
  endif()
  file(READ "${f}" hex HEX)
  string(LENGTH "${hex}" hex_len)
  math(EXPR size "${hex_len} / 2")
  string(REGEX REPLACE "([0-9a-f][0-9a-f])" "0x\\1," bytes "${hex}")
  string(APPEND web_arrays "const unsigned char kAsset${web_count}[] = {${bytes}0x00};\n")
  string(APPEND web_entries
    "    {\"${name}\", \"${type}\", reinterpret_cast<const char*>(kAsset${web_count}), ${size}ul},\n")
  math(EXPR web_count "${web_count} + 1")
endforeach()
if(web_count EQUAL 0)
  set(web_entries "    {nullptr, nullptr, nullptr, 0ul},\n")
endif()
set(web_assets_cpp ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp)
file(WRITE ${web_assets_cpp}.in
  "// Generated from web/ by src/web/CMakeLists.txt: do not edit.\n"
  "namespace mealassist::web::detail {\n\n"
  "struct EmbeddedAsset {\n  const char* name;\n  const char* content_type;\n  const char* body;\n"
  "  unsigned long size;\n};\n"
  "extern const EmbeddedAsset kWebAssets[];\n"
  "extern const unsigned long kWebAssetCount;\n\n"
  "namespace {\n${web_arrays}}  // namespace\n\n"
  "const EmbeddedAsset kWebAssets[] = {\n${web_entries}};\n"
  "const unsigned long kWebAssetCount = ${web_count};\n\n"
  "}  // namespace mealassist::web::detail\n")
configure_file(${web_assets_cpp}.in ${web_assets_cpp} COPYONLY)

add_mealassist_library(NAME web SOURCES access.cpp dashboard.cpp ${web_assets_cpp}
  DEPS mealassist::app mealassist::io mealassist::stereo mealassist::arm mealassist::control
       nlohmann_json::nlohmann_json ${OpenCV_LIBS} Threads::Threads
  PRIVATE_DEPS PkgConfig::HTTPLIB)
