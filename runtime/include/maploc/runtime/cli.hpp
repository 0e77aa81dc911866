#pragma once
// How modules and tools add subcommands to the one `maploc` executable (runtime/src/main.cpp).
//
// Each module keeps its commands in modules/<name>/src/<name>_cli.cpp and defines one
// Register<Name>Cli(Cli&) below; main() calls them all. A command's callback runs the work and
// stores its exit code in cli.exit_code; a maploc::Error (or any std::exception) thrown from a
// callback is printed as `maploc <command>: error: <message>` and exits with status 1.
#include <cstdlib>
#include <string>

#include <CLI/CLI.hpp>

namespace maploc::cli {

/// Number checks for options. CLI11's NonNegativeNumber and PositiveNumber are ranges up to the
/// largest double and print all of its 309 digits; these say what is expected and what was given.
inline CLI::Validator NumberAboveZero(bool zero_ok) {
  const std::string want = zero_ok ? ">= 0" : "> 0";
  return CLI::Validator(
      [zero_ok, want](std::string& s) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(s.c_str(), &end);
        if (s.empty() || end != s.c_str() + s.size()) return "expected a number " + want + ", got '" + s + "'";
        if (zero_ok ? v >= 0.0 : v > 0.0) return std::string();
        return "expected " + want + ", got " + s;
      },
      "NUMBER " + want);
}
inline CLI::Validator NonNegative() { return NumberAboveZero(true); }
inline CLI::Validator Positive() { return NumberAboveZero(false); }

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
