# modules/vo: algorithm core (maploc_vo, no LCM), node adapter and CLI commands (maploc_vo_cli).
add_library(maploc_vo_cli STATIC src/vo_cli.cpp)
target_link_libraries(maploc_vo_cli PUBLIC maploc_runtime)
