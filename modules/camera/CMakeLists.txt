# modules/camera: algorithm core (maploc_camera, no LCM), node adapter and CLI commands (maploc_camera_cli).
add_library(maploc_camera_cli STATIC src/camera_cli.cpp)
target_link_libraries(maploc_camera_cli PUBLIC maploc_runtime)
