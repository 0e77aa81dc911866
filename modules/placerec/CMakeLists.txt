# modules/placerec: algorithm core (maploc_placerec, no LCM), node adapter and CLI commands (maploc_placerec_cli).
add_library(maploc_placerec_cli STATIC src/placerec_cli.cpp)
target_link_libraries(maploc_placerec_cli PUBLIC maploc_runtime)
