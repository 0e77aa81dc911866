#include "maploc/runtime/cli.hpp"

namespace maploc {
void RegisterVoCli(cli::Cli& /*cli*/) {}
}  // namespace maploc
