# modules/placerec: algorithm core (maploc_placerec, no LCM), node adapter and CLI commands (maploc_placerec_cli).
maploc_add_library(maploc_placerec
  SOURCES src/dird.cpp src/l1.cpp src/database.cpp src/matcher.cpp src/logistic_fit.cpp src/vpr_eval.cpp src/sad_baseline.cpp src/placedb.cpp
  DEPS maploc_common opencv_core opencv_imgproc)

add_library(maploc_placerec_cli STATIC
  src/placerec_cli.cpp src/placerec_node.cpp src/bench_placerec.cpp src/bench_util.cpp src/placedb_cli.cpp)
target_link_libraries(maploc_placerec_cli PUBLIC maploc_runtime maploc_placerec PRIVATE maploc_map opencv_imgcodecs)
target_include_directories(maploc_placerec_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_definitions(maploc_placerec_cli PRIVATE MAPLOC_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

maploc_add_test(placerec_test
  SOURCES test/dird_test.cpp test/l1_test.cpp test/database_test.cpp test/matcher_test.cpp test/eval_test.cpp test/placedb_test.cpp
  DEPS maploc_placerec opencv_imgcodecs)

maploc_add_test(placerec_node_test
  SOURCES test/placerec_node_test.cpp
  DEPS maploc_placerec_cli opencv_imgcodecs)
