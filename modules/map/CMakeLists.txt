# modules/map: algorithm core (maploc_map, no LCM), node adapter and CLI commands (maploc_map_cli).
add_library(maploc_map_cli STATIC src/map_cli.cpp)
target_link_libraries(maploc_map_cli PUBLIC maploc_runtime)
