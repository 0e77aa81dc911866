#include "maploc/runtime/cli.hpp"

namespace maploc {
void RegisterRuntimeCli(cli::Cli& /*cli*/) {}
}  // namespace maploc
