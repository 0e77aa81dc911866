# modules/vo: algorithm core (maploc_vo, no LCM), node adapter (maploc_vo_node) and CLI commands
# (maploc_vo_tools).
maploc_add_library(maploc_vo
  SOURCES src/camera_model.cpp src/stereo_pose.cpp src/stereo_odometry.cpp src/klt.cpp src/fast_detector.cpp
          src/planar.cpp src/mono_odometry.cpp
  DEPS maploc_common Eigen3::Eigen fmt::fmt
       opencv_core opencv_imgproc opencv_video opencv_calib3d)
target_include_directories(maploc_vo PUBLIC ${OpenCV_INCLUDE_DIRS})

maploc_add_adapter(maploc_vo_node node SOURCES vo_node.cpp camera_file.cpp DEPS maploc_runtime maploc_vo maploc_lcmtypes)
maploc_add_adapter(maploc_vo_tools tools SOURCES vo_cli.cpp vo_bench.cpp vo_bench_mono.cpp viso2_anchor.cpp
  DEPS maploc_runtime maploc_vo maploc_vo_node maploc_eval opencv_imgcodecs)

maploc_add_test(vo_test
  SOURCES test/stereo_pose_test.cpp test/planar_test.cpp test/stereo_odometry_test.cpp test/mono_odometry_test.cpp
  DEPS maploc_vo maploc_eval opencv_imgcodecs)
maploc_add_test(vo_node_test SOURCES test/vo_node_test.cpp DEPS maploc_vo_node maploc_eval opencv_imgcodecs)
# Its own executable: it replaces operator new and the malloc family to count allocations.
maploc_add_test(vo_alloc_test SOURCES test/vo_alloc_test.cpp DEPS maploc_vo maploc_eval opencv_imgcodecs)
set_source_files_properties(src/klt.cpp src/fast_detector.cpp PROPERTIES COMPILE_OPTIONS "-O3")
