# tools/: converters, monitor, map view (view/), lcm-spy wrapper and benchmarks (linked into `maploc`).
add_library(maploc_tools STATIC tools_cli.cpp kitti2lcm.cpp rig2lcm.cpp top.cpp spy.cpp bench_runtime.cpp
  bench_load.cpp bench_load_data.cpp)
add_subdirectory(view)
target_link_libraries(maploc_tools PUBLIC maploc_runtime maploc_camera_node maploc_view)
target_compile_definitions(maploc_tools PRIVATE
  MAPLOC_LCM_JAR="${MAPLOC_LCM_JAR}"
  MAPLOC_TYPES_JAR="${CMAKE_BINARY_DIR}/share/java/maploc_lcmtypes.jar")
