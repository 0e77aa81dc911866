# modules/camera: core (maploc_camera: KITTI stereo frames, N-camera rig folders, the KITTI stand-in
# rig), node adapters (maploc_camera_node: `camera`, `pano_camera`), CLI (maploc_camera_tools).
maploc_add_library(maploc_camera
  SOURCES src/stereo_source.cpp src/rig.cpp src/rig_standin.cpp
  DEPS maploc_common opencv_core opencv_imgcodecs opencv_imgproc)
maploc_add_adapter(maploc_camera_node node SOURCES camera_node.cpp pano_node.cpp DEPS maploc_runtime maploc_camera maploc_lcmtypes)
maploc_add_adapter(maploc_camera_tools tools SOURCES camera_cli.cpp rig_cli.cpp DEPS maploc_camera_node)

maploc_add_test(camera_test SOURCES test/camera_test.cpp test/rig_test.cpp DEPS maploc_camera_node)
