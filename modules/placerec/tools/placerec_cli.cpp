// Registers the placerec commands: `maploc bench placerec`, `maploc bench placerec-scaling`,
// `maploc placedb build|info|fit`.
#include "bench_util.hpp"
#include "placerec_node.hpp"
#include "maploc/runtime/cli.hpp"

namespace maploc {
void RegisterPlacerecCli(cli::Cli& cli) {
  placerec::RegisterPlacerecNode();
  placerec::RegisterPlacerecBench(cli);
  placerec::RegisterPlacedbCli(cli);
}
}  // namespace maploc
