#include "maploc/runtime/cli.hpp"

namespace maploc {
void RegisterGraphCli(cli::Cli& /*cli*/) {}
}  // namespace maploc
