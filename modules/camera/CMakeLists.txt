# modules/camera: core (maploc_camera: KITTI frame source), node adapter (maploc_camera_node),
# module registration (maploc_camera_tools).
maploc_add_library(maploc_camera
  SOURCES src/stereo_source.cpp
  DEPS maploc_common opencv_core opencv_imgcodecs)
maploc_add_adapter(maploc_camera_node node SOURCES camera_node.cpp DEPS maploc_runtime maploc_camera maploc_lcmtypes)
maploc_add_adapter(maploc_camera_tools tools SOURCES camera_cli.cpp DEPS maploc_camera_node)

maploc_add_test(camera_test SOURCES test/camera_test.cpp DEPS maploc_camera_node)
