# Shared math and small utilities (no LCM, no threads): SE(2), time, percentiles, KITTI files.
maploc_add_library(maploc_common
  SOURCES src/kitti.cpp src/result.cpp src/strings.cpp
  DEPS Eigen3::Eigen fmt::fmt)
maploc_add_test(common_test SOURCES test/se2_test.cpp test/kitti_test.cpp test/strings_test.cpp DEPS maploc_common)
