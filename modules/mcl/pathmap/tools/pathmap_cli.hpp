#pragma once
// CLI of the Path-Map MCL: `maploc bench pathmap`. Called from RegisterMclCli (modules/mcl).
#include "maploc/runtime/cli.hpp"

namespace maploc::pathmap {
void RegisterPathMapCli(cli::Cli& cli);
}  // namespace maploc::pathmap
