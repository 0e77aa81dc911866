# modules/graph: algorithm core (maploc_graph, no LCM), node adapter and CLI commands (maploc_graph_cli).
maploc_add_library(maploc_graph
  SOURCES src/graph.cpp src/edges.cpp src/solver.cpp src/solver_init.cpp src/solver_marginals.cpp src/io.cpp src/builder.cpp
  DEPS maploc_common Eigen3::Eigen CHOLMOD::CHOLMOD)

add_library(maploc_graph_cli STATIC src/graph_cli.cpp src/graph_node.cpp src/bench_online.cpp src/eval_run.cpp)
target_link_libraries(maploc_graph_cli PUBLIC maploc_runtime maploc_graph maploc_lcmtypes maploc_map)
target_include_directories(maploc_graph_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# Default data path <project>/../shared/data (see graph_cli.cpp).
target_compile_definitions(maploc_graph_cli PRIVATE MAPLOC_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

maploc_add_test(graph_test
  SOURCES test/edges_test.cpp test/solver_test.cpp test/io_test.cpp test/builder_test.cpp test/odom_model_test.cpp
  DEPS maploc_graph)
maploc_add_test(graph_node_test
  SOURCES test/graph_node_test.cpp test/eval_run_test.cpp
  DEPS maploc_graph_cli)
target_include_directories(graph_node_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
