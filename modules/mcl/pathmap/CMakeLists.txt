# modules/mcl/pathmap: Path-Map MCL of paper B (Burger et al. IROS 2019). Core library without
# LCM (maploc_mcl_pathmap) and its tests.
maploc_add_library(maploc_mcl_pathmap
  SOURCES src/path_map.cpp src/measurement.cpp src/pathmap_mcl.cpp src/synthetic.cpp
  DEPS maploc_common Eigen3::Eigen)
maploc_add_test(mcl_pathmap_test
  SOURCES test/path_map_test.cpp test/measurement_test.cpp test/pathmap_mcl_test.cpp
  DEPS maploc_mcl_pathmap)
