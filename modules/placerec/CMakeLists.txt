# modules/placerec: algorithm core (maploc_placerec, no LCM), node adapter (maploc_placerec_node)
# and CLI commands (maploc_placerec_tools).
maploc_add_library(maploc_placerec
  SOURCES src/dird.cpp src/l1.cpp src/database.cpp src/matcher.cpp src/logistic_fit.cpp src/sad_baseline.cpp src/placedb.cpp src/codes.cpp
  DEPS maploc_common opencv_core opencv_imgproc)

maploc_add_adapter(maploc_placerec_node node SOURCES placerec_node.cpp
  DEPS maploc_runtime maploc_placerec maploc_lcmtypes opencv_imgcodecs)
maploc_add_adapter(maploc_placerec_tools tools
  SOURCES placerec_cli.cpp bench_placerec.cpp bench_search.cpp bench_util.cpp placedb_cli.cpp vpr_eval.cpp
  DEPS maploc_runtime maploc_placerec maploc_placerec_node maploc_map opencv_imgcodecs)

maploc_add_test(placerec_test
  SOURCES test/dird_test.cpp test/l1_test.cpp test/database_test.cpp test/matcher_test.cpp test/eval_test.cpp test/placedb_test.cpp
  DEPS maploc_placerec maploc_placerec_tools opencv_imgcodecs)

maploc_add_test(placerec_node_test
  SOURCES test/placerec_node_test.cpp
  DEPS maploc_placerec_tools opencv_imgcodecs)

# Own executable: it replaces the global operator new to count allocations.
maploc_add_test(placerec_codes_test
  SOURCES test/codes_test.cpp
  DEPS maploc_placerec maploc_camera opencv_imgcodecs opencv_imgproc)
if(TARGET placerec_codes_test)
  # GCC cannot see that the replaced operator new/delete pair malloc/free.
  target_compile_options(placerec_codes_test PRIVATE -Wno-mismatched-new-delete)
endif()
