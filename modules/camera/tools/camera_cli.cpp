#include "camera_node.hpp"
#include "maploc/runtime/cli.hpp"

namespace maploc {
namespace camera {
void RegisterRigCli(cli::Cli& cli);  // rig_cli.cpp
}
void RegisterCameraCli(cli::Cli& cli) {
  camera::RegisterCameraModule();
  camera::RegisterPanoCameraModule();
  camera::RegisterRigCli(cli);
}
}  // namespace maploc
