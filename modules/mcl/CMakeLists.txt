# modules/mcl: algorithm core (maploc_mcl, no LCM), node adapter and CLI commands (maploc_mcl_cli).
add_library(maploc_mcl_cli STATIC src/mcl_cli.cpp)
target_link_libraries(maploc_mcl_cli PUBLIC maploc_runtime)
add_subdirectory(pathmap)
