#include "maploc/runtime/cli.hpp"

namespace maploc {
void RegisterPlacerecCli(cli::Cli& /*cli*/) {}
}  // namespace maploc
