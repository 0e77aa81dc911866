#include "maploc/runtime/cli.hpp"

namespace maploc {
void RegisterMapCli(cli::Cli& /*cli*/) {}
}  // namespace maploc
