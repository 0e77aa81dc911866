#pragma once
// Registration of the tools' subcommands (called from RegisterToolsCli in tools_cli.cpp).
#include "maploc/runtime/cli.hpp"

namespace maploc::tools {
void RegisterKitti2Lcm(cli::Cli& cli);
void RegisterRig2Lcm(cli::Cli& cli);
void RegisterTop(cli::Cli& cli);
void RegisterSpy(cli::Cli& cli);
void RegisterBenchRuntime(cli::Cli& cli);
void RegisterBenchLoad(cli::Cli& cli);
void RegisterView(cli::Cli& cli);  // tools/view
}  // namespace maploc::tools
