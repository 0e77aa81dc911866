#include "maploc/runtime/cli.hpp"

namespace maploc {
void RegisterMclCli(cli::Cli& /*cli*/) {}
}  // namespace maploc
