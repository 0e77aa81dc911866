# modules/mcl: algorithm core (maploc_mcl, no LCM), node adapter and CLI commands (maploc_mcl_cli).
maploc_add_library(maploc_mcl
  SOURCES src/filter.cpp src/sampling.cpp src/road_field.cpp src/road_mcl.cpp src/chamfer_kernels.cpp src/road_mcl_params.cpp src/road_mcl_factory.cpp
  DEPS maploc_common maploc_map Eigen3::Eigen)
# The chamfer kernels promise bit-identical per-point terms on every path (chamfer_kernels.hpp):
# no a*b+c contraction into FMA even when a build adds -march flags.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/chamfer_kernels.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
endif()

# Paper B's Path-Map filter (branch pathmap) lives in pathmap/ with its own CMakeLists.txt.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/pathmap/CMakeLists.txt)
  add_subdirectory(pathmap)
endif()

# Scenario generator, replay/evaluator, benchmarks and plots (LCM logs, OpenCV PNGs).
add_library(maploc_mcl_cli STATIC src/mcl_cli.cpp src/scenario.cpp src/sim_features.cpp src/replay.cpp src/eval.cpp
            src/bench.cpp src/plot.cpp src/mcl_node.cpp)
target_link_libraries(maploc_mcl_cli PUBLIC maploc_runtime maploc_mcl maploc_map maploc_lcmtypes
                      opencv_core opencv_imgproc opencv_imgcodecs)
target_compile_definitions(maploc_mcl_cli PRIVATE MAPLOC_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                           MAPLOC_BINARY_DIR="${CMAKE_BINARY_DIR}")
if(TARGET maploc_mcl_pathmap)
  target_link_libraries(maploc_mcl_cli PUBLIC maploc_mcl_pathmap)
  target_compile_definitions(maploc_mcl_cli PRIVATE MAPLOC_HAVE_PATHMAP=1)
endif()
if(TARGET maploc_mcl_pathmap_cli)  # maploc bench pathmap (modules/mcl/pathmap)
  target_link_libraries(maploc_mcl_cli PUBLIC maploc_mcl_pathmap_cli)
endif()

maploc_add_test(mcl_test SOURCES test/road_mcl_test.cpp test/road_mcl_extensions_test.cpp DEPS maploc_mcl)
maploc_add_test(mcl_chamfer_simd_test SOURCES test/chamfer_simd_test.cpp DEPS maploc_mcl maploc_map)
maploc_add_test(mcl_scenario_test SOURCES test/scenario_test.cpp DEPS maploc_mcl_cli)
maploc_add_test(mcl_sim_features_test SOURCES test/sim_features_test.cpp DEPS maploc_mcl_cli)
