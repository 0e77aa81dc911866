# tools/: converters, replay, monitor, evaluation and benchmarks (linked into `maploc`).
add_library(maploc_tools STATIC tools_cli.cpp)
target_link_libraries(maploc_tools PUBLIC maploc_runtime)
