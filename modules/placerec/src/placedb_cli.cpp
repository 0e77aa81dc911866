#include "bench_util.hpp"

namespace maploc::placerec {
void RegisterPlacedbCli(cli::Cli& /*cli*/) {}
}  // namespace maploc::placerec
