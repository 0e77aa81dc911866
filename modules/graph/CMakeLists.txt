# modules/graph: algorithm core (maploc_graph, no LCM), node adapter (maploc_graph_node) and CLI
# commands (maploc_graph_tools).
maploc_add_library(maploc_graph
  SOURCES src/graph.cpp src/edges.cpp src/solver.cpp src/solver_impl.cpp src/solver_init.cpp src/solver_marginals.cpp src/block_cholesky.cpp src/perturb.cpp src/io.cpp src/builder.cpp src/enrich.cpp
  DEPS maploc_common Eigen3::Eigen CHOLMOD::CHOLMOD)
target_include_directories(maploc_graph PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)

maploc_add_adapter(maploc_graph_node node SOURCES graph_node.cpp map_out.cpp
  DEPS maploc_runtime maploc_graph maploc_common_node maploc_lcmtypes maploc_map)
maploc_add_adapter(maploc_graph_tools tools SOURCES graph_cli.cpp bench_graph.cpp gtsam_anchor.cpp bench_online.cpp eval_run.cpp graph_map.cpp
  DEPS maploc_runtime maploc_graph maploc_graph_node maploc_lcmtypes maploc_map maploc_eval)

maploc_add_test(graph_test
  SOURCES test/edges_test.cpp test/solver_test.cpp test/io_test.cpp test/builder_test.cpp test/odom_model_test.cpp test/enrich_test.cpp test/perturb_test.cpp
  DEPS maploc_graph)
maploc_add_test(graph_node_test
  SOURCES test/graph_node_test.cpp test/eval_run_test.cpp test/map_out_test.cpp
  DEPS maploc_graph_tools)
