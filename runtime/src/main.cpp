// The maploc executable: one binary, subcommands registered by the modules (see cli.hpp).
#include <cstdio>
#include <exception>

#include "maploc/runtime/cli.hpp"

int main(int argc, char** argv) {
  CLI::App app{"maploc: real-time map-based localization (VO + place recognition + OSM MCL + map-aware SLAM)\n"
               "Example: maploc run --config config/kitti_demo.yaml --replay out/demo.lcm --lockstep"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "maploc 0.1.0");
  maploc::cli::Cli cli;
  cli.root = &app;
  cli.bench = app.add_subcommand("bench", "Benchmarks: print a table and a final `RESULT {json}` line");
  cli.bench->require_subcommand(1);

  maploc::RegisterRuntimeCli(cli);
  maploc::RegisterCameraCli(cli);
  maploc::RegisterVoCli(cli);
  maploc::RegisterPlacerecCli(cli);
  maploc::RegisterMapCli(cli);
  maploc::RegisterMclCli(cli);
  maploc::RegisterLandmarksCli(cli);
  maploc::RegisterGraphCli(cli);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    // Name the command that failed so a user running a pipeline knows which step broke.
    std::string cmd = "maploc";
    for (const CLI::App* sub = &app; sub != nullptr;) {
      const auto subs = sub->get_subcommands();
      if (subs.empty()) break;
      sub = subs.front();
      cmd += " " + sub->get_name();
    }
    std::fprintf(stderr, "%s: error: %s\n", cmd.c_str(), e.what());
    return 1;
  }
  return cli.exit_code;
}
