#include "maploc/runtime/cli.hpp"

namespace maploc {
void RegisterCameraCli(cli::Cli& /*cli*/) {}
}  // namespace maploc
