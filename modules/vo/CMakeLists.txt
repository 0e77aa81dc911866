# modules/vo: algorithm core (maploc_vo, no LCM), node adapter and CLI commands (maploc_vo_cli).
maploc_add_library(maploc_vo
  SOURCES src/camera_model.cpp src/stereo_pose.cpp src/stereo_odometry.cpp src/planar.cpp
          src/trajectory.cpp src/plot.cpp src/mono_odometry.cpp
  DEPS maploc_common Eigen3::Eigen fmt::fmt yaml-cpp
       opencv_core opencv_imgproc opencv_imgcodecs opencv_features2d opencv_video opencv_calib3d)
target_include_directories(maploc_vo PUBLIC ${OpenCV_INCLUDE_DIRS})

# The node adapter (the only part that knows LCM and the runtime).
add_library(maploc_vo_node STATIC src/vo_node.cpp)
target_link_libraries(maploc_vo_node PUBLIC maploc_runtime maploc_vo)
target_include_directories(maploc_vo_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)

add_library(maploc_vo_cli STATIC src/vo_cli.cpp src/vo_bench.cpp src/vo_bench_mono.cpp)
target_link_libraries(maploc_vo_cli PUBLIC maploc_runtime maploc_vo maploc_vo_node)
target_compile_definitions(maploc_vo_cli PRIVATE MAPLOC_VO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

maploc_add_test(vo_test
  SOURCES test/stereo_pose_test.cpp test/planar_test.cpp test/stereo_odometry_test.cpp test/mono_odometry_test.cpp
  DEPS maploc_vo)
maploc_add_test(vo_node_test SOURCES test/vo_node_test.cpp DEPS maploc_vo_node)
