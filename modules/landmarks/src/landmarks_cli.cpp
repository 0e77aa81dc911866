#include "maploc/runtime/cli.hpp"

namespace maploc {
void RegisterLandmarksCli(cli::Cli& /*cli*/) {}
}  // namespace maploc
