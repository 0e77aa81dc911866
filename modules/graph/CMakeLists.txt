# modules/graph: algorithm core (maploc_graph, no LCM), node adapter and CLI commands (maploc_graph_cli).
add_library(maploc_graph_cli STATIC src/graph_cli.cpp)
target_link_libraries(maploc_graph_cli PUBLIC maploc_runtime)
