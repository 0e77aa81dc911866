# modules/camera: core (maploc_camera: KITTI frames, no LCM), node adapter and CLI hook (maploc_camera_cli).
maploc_add_library(maploc_camera
  SOURCES src/stereo_source.cpp
  DEPS maploc_common maploc_lcmtypes opencv_core opencv_imgcodecs)

add_library(maploc_camera_cli STATIC src/camera_cli.cpp src/camera_node.cpp)
target_link_libraries(maploc_camera_cli PUBLIC maploc_runtime maploc_camera)

maploc_add_test(camera_test SOURCES test/camera_test.cpp DEPS maploc_camera_cli)
