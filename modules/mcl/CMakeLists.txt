# modules/mcl: algorithm core (maploc_mcl, no LCM), node adapter and CLI commands (maploc_mcl_cli).
maploc_add_library(maploc_mcl
  SOURCES src/filter.cpp
  DEPS maploc_common Eigen3::Eigen)

# Paper B's Path-Map filter (branch pathmap) lives in pathmap/ with its own CMakeLists.txt.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/pathmap/CMakeLists.txt)
  add_subdirectory(pathmap)
endif()

add_library(maploc_mcl_cli STATIC src/mcl_cli.cpp)
target_link_libraries(maploc_mcl_cli PUBLIC maploc_runtime maploc_mcl)
if(TARGET maploc_mcl_pathmap_cli)
  target_link_libraries(maploc_mcl_cli PUBLIC maploc_mcl_pathmap_cli)
  target_compile_definitions(maploc_mcl_cli PRIVATE MAPLOC_HAVE_PATHMAP)
endif()
