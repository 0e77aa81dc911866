# Shared math and small utilities (no LCM, no threads): SE(2) with Jacobians, the planar odometry
# increment, the map feature type with its kd-tree, numeric Jacobians for tests, time, percentiles, KITTI files.
maploc_add_library(maploc_common
  SOURCES src/data_dir.cpp src/kitti.cpp src/map_feature.cpp src/result.cpp src/strings.cpp
  DEPS Eigen3::Eigen fmt::fmt)
maploc_add_test(common_test SOURCES test/se2_test.cpp test/kitti_test.cpp test/strings_test.cpp DEPS maploc_common)

# Node-level conversions between lcmtypes and the common types, used by every node and tool.
add_library(maploc_common_node STATIC node/src/odometry_msg.cpp)
target_include_directories(maploc_common_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/node/include)
target_link_libraries(maploc_common_node PUBLIC maploc_common maploc_lcmtypes)
maploc_add_test(common_node_test SOURCES test/odometry_msg_test.cpp DEPS maploc_common_node)

# The project's source and build folders for the adapters, tools and tests (build_paths.hpp).
configure_file(src/build_paths.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/build_paths.cpp @ONLY)
add_library(maploc_build_paths STATIC ${CMAKE_CURRENT_BINARY_DIR}/build_paths.cpp)
target_include_directories(maploc_build_paths PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
