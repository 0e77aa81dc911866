# tools/view: `maploc view`, the browser map view (a separate process on the bus, or a log player).
# cpp-httplib is Debian's compiled libcpp-httplib (its pkg-config flags select the library's ABI).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB QUIET IMPORTED_TARGET cpp-httplib)
if(NOT HTTPLIB_FOUND)
  message(FATAL_ERROR "cpp-httplib not found (pkg-config cpp-httplib): run scripts/setup, or apt-get install libcpp-httplib-dev")
endif()

set(_assets ${CMAKE_CURRENT_SOURCE_DIR}/assets/index.html ${CMAKE_CURRENT_SOURCE_DIR}/assets/app.js)
set(_assets_cpp ${CMAKE_CURRENT_BINARY_DIR}/view_assets.cpp)
add_custom_command(OUTPUT ${_assets_cpp}
  COMMAND ${CMAKE_COMMAND} -DOUT=${_assets_cpp} -DASSET_DIR=${CMAKE_CURRENT_SOURCE_DIR}/assets
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  DEPENDS ${_assets} ${CMAKE_CURRENT_SOURCE_DIR}/embed_assets.cmake
  COMMENT "Embedding the map view's page" VERBATIM)

add_library(maploc_view STATIC view_state.cpp view_server.cpp view_cli.cpp ${_assets_cpp})
target_include_directories(maploc_view PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(maploc_view PUBLIC maploc_runtime maploc_map maploc_lcmtypes yaml-cpp PkgConfig::HTTPLIB
  maploc_build_paths)
