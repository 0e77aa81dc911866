# The runtime: bus over LCM, module contract, executors, stats, strict config, the maploc process.
maploc_add_library(maploc_runtime
  SOURCES src/config.cpp src/histogram.cpp src/mailbox.cpp src/clock.cpp src/module.cpp src/bus.cpp
          src/lcm_log.cpp src/log_dispatch.cpp src/types.cpp src/runtime.cpp src/executors.cpp src/progress.cpp
          src/builtin_modules.cpp src/subprocess.cpp src/bus_export.cpp src/watchdog.cpp
  DEPS maploc_common maploc_lcmtypes CLI11::CLI11 spdlog::spdlog yaml-cpp Threads::Threads)

# `maploc run` + the tools' commands; only the executable links it (modules link maploc_runtime).
add_library(maploc_runtime_cli STATIC src/runtime_cli.cpp)
target_link_libraries(maploc_runtime_cli PUBLIC maploc_runtime maploc_tools)

add_executable(maploc src/main.cpp)
target_link_libraries(maploc PRIVATE maploc_runtime_cli
  maploc_camera_tools maploc_vo_tools maploc_placerec_tools maploc_map_tools
  maploc_mcl_tools maploc_landmarks_tools maploc_graph_tools)

maploc_add_test(runtime_test
  SOURCES test/config_test.cpp test/mailbox_test.cpp test/histogram_test.cpp test/clock_test.cpp
          test/lcm_log_test.cpp test/log_dispatch_test.cpp test/executor_test.cpp test/example_module_test.cpp
          test/watchdog_test.cpp
  DEPS maploc_runtime)

# Own executable: it replaces the global operator new to count allocations.
maploc_add_test(runtime_alloc_test SOURCES test/alloc_test.cpp DEPS maploc_runtime)
if(TARGET runtime_alloc_test)
  # GCC cannot see that the replaced operator new/delete pair malloc/free.
  target_compile_options(runtime_alloc_test PRIVATE -Wno-mismatched-new-delete)
endif()
