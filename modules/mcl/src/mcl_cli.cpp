#include "maploc/runtime/cli.hpp"

#ifdef MAPLOC_HAVE_PATHMAP
#include "maploc/mcl/pathmap/pathmap_cli.hpp"
#endif

namespace maploc {
void RegisterMclCli(cli::Cli& cli) {
#ifdef MAPLOC_HAVE_PATHMAP
  pathmap::RegisterPathMapCli(cli);  // maploc bench pathmap
#endif
  (void)cli;
}
}  // namespace maploc
