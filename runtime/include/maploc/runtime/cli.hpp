#pragma once
// How modules and tools add subcommands to the one `maploc` executable (runtime/src/main.cpp).
//
// Each module keeps its commands in modules/<name>/src/<name>_cli.cpp and defines one
// Register<Name>Cli(Cli&) below; main() calls them all. A command's callback runs the work and
// stores its exit code in cli.exit_code; a maploc::Error (or any std::exception) thrown from a
// callback is printed as `maploc <command>: error: <message>` and exits with status 1.
#include <CLI/CLI.hpp>

namespace maploc::cli {

struct Cli {
  CLI::App* root = nullptr;   // `maploc <command>`
  CLI::App* bench = nullptr;  // `maploc bench <name>` (benchmarks: tables + RESULT line)
  int exit_code = 0;
};

}  // namespace maploc::cli

namespace maploc {
void RegisterRuntimeCli(cli::Cli& cli);    // run, top, spy, kitti2lcm, bench runtime (runtime/, tools/)
void RegisterCameraCli(cli::Cli& cli);     // modules/camera
void RegisterVoCli(cli::Cli& cli);         // modules/vo: bench vo
void RegisterPlacerecCli(cli::Cli& cli);   // modules/placerec: placedb, bench placerec
void RegisterMapCli(cli::Cli& cli);        // modules/map: map compile|info|render|gps-check
void RegisterMclCli(cli::Cli& cli);        // modules/mcl: scenario, eval, bench mcl
void RegisterLandmarksCli(cli::Cli& cli);  // modules/landmarks
void RegisterGraphCli(cli::Cli& cli);      // modules/graph: bench graph
}  // namespace maploc
