# Shared math and small utilities (no LCM, no threads): SE(2), time, percentiles, KITTI files.
maploc_add_library(maploc_common
  SOURCES src/data_dir.cpp src/kitti.cpp src/result.cpp src/strings.cpp
  DEPS Eigen3::Eigen fmt::fmt)
maploc_add_test(common_test SOURCES test/se2_test.cpp test/kitti_test.cpp test/strings_test.cpp DEPS maploc_common)

# The project's source and build folders for the adapters, tools and tests (build_paths.hpp).
configure_file(src/build_paths.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/build_paths.cpp @ONLY)
add_library(maploc_build_paths STATIC ${CMAKE_CURRENT_BINARY_DIR}/build_paths.cpp)
target_include_directories(maploc_build_paths PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
