#include "maploc/runtime/cli.hpp"

namespace maploc {
void RegisterToolsCli(cli::Cli& /*cli*/) {}
}  // namespace maploc
