# The runtime: bus over LCM, module contract, executors, stats, config, the maploc main process.
maploc_add_library(maploc_runtime
  SOURCES src/runtime_cli.cpp
  DEPS maploc_common maploc_lcmtypes CLI11::CLI11 spdlog::spdlog yaml-cpp Threads::Threads)

add_executable(maploc src/main.cpp)
target_link_libraries(maploc PRIVATE maploc_runtime
  maploc_camera_cli maploc_vo_cli maploc_placerec_cli maploc_map_cli
  maploc_mcl_cli maploc_landmarks_cli maploc_graph_cli)
