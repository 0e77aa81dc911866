#include "maploc/runtime/cli.hpp"
#include "tools.hpp"

namespace maploc {
void RegisterToolsCli(cli::Cli& cli) {
  tools::RegisterKitti2Lcm(cli);
  tools::RegisterRig2Lcm(cli);
  tools::RegisterTop(cli);
  tools::RegisterSpy(cli);
  tools::RegisterBenchRuntime(cli);
  tools::RegisterBenchLoad(cli);
  tools::RegisterView(cli);
}
}  // namespace maploc
