#include "camera_node.hpp"
#include "maploc/runtime/cli.hpp"

namespace maploc {
void RegisterCameraCli(cli::Cli& /*cli*/) { camera::RegisterCameraModule(); }
}  // namespace maploc
