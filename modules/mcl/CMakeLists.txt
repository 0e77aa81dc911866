# modules/mcl: algorithm core (maploc_mcl, no LCM), node adapter (maploc_mcl_node) and CLI commands,
# evaluator and benchmarks (maploc_mcl_tools).
maploc_add_library(maploc_mcl
  SOURCES src/filter.cpp src/sampling.cpp src/road_field.cpp src/road_mcl.cpp src/road_mcl_global.cpp src/road_mcl_hypotheses.cpp src/road_mcl_offmap.cpp
          src/road_mcl_anchors.cpp
          src/trajectory_window.cpp src/chamfer_kernels.cpp src/road_mcl_params.cpp src/road_mcl_factory.cpp
  DEPS maploc_common maploc_map Eigen3::Eigen)
# The chamfer kernels promise bit-identical per-point terms on every path (chamfer_kernels.hpp):
# no a*b+c contraction into FMA even when a build adds -march flags.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/chamfer_kernels.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
endif()

# Paper B's Path-Map filter lives in pathmap/ with its own CMakeLists.txt.
add_subdirectory(pathmap)

maploc_add_adapter(maploc_mcl_node node SOURCES mcl_node.cpp
  DEPS maploc_runtime maploc_mcl maploc_mcl_pathmap maploc_map maploc_common_node maploc_lcmtypes)
target_compile_definitions(maploc_mcl_node PRIVATE MAPLOC_HAVE_PATHMAP=1)
maploc_add_adapter(maploc_mcl_tools tools SOURCES mcl_cli.cpp replay.cpp eval.cpp eval_config.cpp bench.cpp unmap.cpp
  DEPS maploc_runtime maploc_mcl maploc_mcl_node maploc_mcl_pathmap maploc_mcl_pathmap_tools maploc_sim
       maploc_map maploc_common_node maploc_lcmtypes maploc_eval opencv_core opencv_imgproc opencv_imgcodecs)
target_compile_definitions(maploc_mcl_tools PRIVATE MAPLOC_HAVE_PATHMAP=1)
# bench mcl times every chamfer kernel (a private header of the core).
target_include_directories(maploc_mcl_tools PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)

maploc_add_test(mcl_test SOURCES test/road_mcl_test.cpp test/road_mcl_extensions_test.cpp test/road_mcl_anchors_test.cpp
  test/road_mcl_tracking_test.cpp test/vo_bridge_test.cpp
  DEPS maploc_mcl maploc_runtime)
# Own executable: it replaces the global operator new to count allocations.
maploc_add_test(mcl_alloc_test SOURCES test/road_mcl_alloc_test.cpp DEPS maploc_mcl)
if(TARGET mcl_alloc_test)
  # GCC cannot see that the replaced operator new/delete pair malloc/free.
  target_compile_options(mcl_alloc_test PRIVATE -Wno-mismatched-new-delete)
endif()
maploc_add_test(mcl_chamfer_simd_test SOURCES test/chamfer_simd_test.cpp DEPS maploc_mcl maploc_map)
maploc_add_test(mcl_scenario_test SOURCES test/scenario_test.cpp DEPS maploc_mcl_tools)
maploc_add_test(mcl_eval_test SOURCES test/eval_modules_test.cpp DEPS maploc_mcl_tools)
maploc_add_test(mcl_global_test SOURCES test/global_search_test.cpp DEPS maploc_mcl maploc_runtime)
maploc_add_test(mcl_offmap_test SOURCES test/offmap_test.cpp DEPS maploc_mcl_tools)
maploc_add_test(mcl_fit_lost_test SOURCES test/fit_lost_test.cpp DEPS maploc_mcl_tools)
maploc_add_test(mcl_hypotheses_test SOURCES test/road_mcl_hypotheses_test.cpp DEPS maploc_mcl_tools)
