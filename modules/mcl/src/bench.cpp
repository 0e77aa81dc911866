// Placeholder until the benchmarks land.
#include "mcl_tools.hpp"
namespace maploc::mcl {
void RegisterBenchCli(cli::Cli&) {}
}  // namespace maploc::mcl
