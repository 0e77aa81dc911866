// `maploc run` (and, through RegisterToolsCli, the tools: kitti2lcm, top, spy, bench runtime).
#include <cstdio>
#include <regex>
#include <memory>
#include <string>
#include <vector>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "maploc/common/error.hpp"
#include "maploc/runtime/builtin_modules.hpp"
#include "maploc/runtime/cli.hpp"
#include "maploc/runtime/log_dispatch.hpp"
#include "maploc/runtime/registry.hpp"
#include "maploc/runtime/runtime.hpp"

namespace maploc {
void RegisterToolsCli(cli::Cli& cli);  // tools/

namespace {
struct RunArgs {
  std::string config, replay, record, replay_channels;
  std::vector<std::string> params;  // --param PATH=VALUE, in order
  double speed = 1.0, duration_s = 0;
  bool lockstep = false, print_config = false, check_config = false, no_progress = false, quiet = false;
  bool list_modules = false;
};
}  // namespace

void UseStderrLogger() {
  if (spdlog::get("maploc") == nullptr) {
    auto logger = spdlog::stderr_color_mt("maploc");
    spdlog::set_default_logger(logger);
  }
}

void RegisterRuntimeCli(cli::Cli& cli) {
  runtime::RegisterBuiltinModules();
  auto args = std::make_shared<RunArgs>();
  CLI::App* run = cli.root->add_subcommand(
      "run",
      "Run the modules of a config: live (default), replaying a log in real time (--replay, --speed) or in "
      "lockstep (--lockstep: deterministic, as fast as possible).\n"
      "Example: maploc run --config config/kitti_demo.yaml --replay out/kitti_06.lcm --lockstep --record out/run.lcm");
  run->add_option("--config,-c", args->config, "YAML configuration file")->check(CLI::ExistingFile);
  run->add_option("--param", args->params,
                  "set a config value as if the file had it: PATH=VALUE with the YAML's dotted key path, "
                  "e.g. --param mcl.road.num_particles=500 (repeatable; the last one of a path wins)")
      ->allow_extra_args(false);
  run->add_option("--replay", args->replay, "LCM log to replay instead of the source modules (sensor drivers)");
  run->add_option("--replay-channels", args->replay_channels, "regex of the log channels to replay (default: all)");
  run->add_option("--speed", args->speed, "replay speed factor (real time = 1)")->check(cli::Positive());
  run->add_flag("--lockstep", args->lockstep, "step all modules on one thread in log order (bit-identical output)");
  run->add_option("--record", args->record, "write every bus message to this LCM log");
  run->add_option("--duration", args->duration_s, "stop after this many seconds of clock time (0 = until the data ends)");
  run->add_flag("--print-config", args->print_config, "print the effective configuration (all keys, defaults included; parameter structs with default, unit and doc) and exit");
  run->add_flag("--check-config", args->check_config, "validate the configuration and exit");
  run->add_flag("--no-progress", args->no_progress, "no progress bar");
  run->add_flag("--quiet,-q", args->quiet, "no summary table");
  run->add_flag("--list-modules", args->list_modules, "list the registered module types and exit");
  run->callback([args, &cli] {
    UseStderrLogger();
    if (args->list_modules) {
      for (const auto& m : runtime::RegisteredModules()) std::printf("%s\n", m.c_str());
      return;
    }
    if (args->config.empty()) throw Error("--config FILE is required (example: maploc run --config config/kitti_demo.yaml)");
    if (args->lockstep && args->speed != 1.0) throw Error("--speed and --lockstep exclude each other");
    runtime::ConfigNode cfg = runtime::ConfigNode::LoadFile(args->config);
    cfg.ApplyOverrides(args->params);
    const bool replay = !args->replay.empty();
    // A module whose every output the replayed log already holds gives way to the log (no
    // second publisher of a channel); --replay-channels narrows what the log plays.
    std::vector<std::string> log_channels;
    if (replay && !args->print_config && !args->check_config) {
      std::regex keep;
      try {
        keep = std::regex(args->replay_channels.empty() ? std::string(".*") : args->replay_channels);
      } catch (const std::regex_error& e) {
        throw Error("--replay-channels '" + args->replay_channels + "' is not a valid regular expression: " + e.what());
      }
      for (const std::string& c : runtime::LogChannels(args->replay))
        if (std::regex_match(c, keep)) log_channels.push_back(c);
    }
    runtime::Runtime rt(cfg, replay, log_channels);
    if (!rt.SkippedByLog().empty()) {
      std::string names;
      for (const auto& n : rt.SkippedByLog()) names += (names.empty() ? "" : ", ") + n;
      std::fprintf(stderr, "maploc run: not run, the log holds their outputs: %s\n", names.c_str());
    }
    if (args->print_config) {
      std::printf("%s", rt.EffectiveYaml().c_str());
      return;
    }
    if (args->check_config) {
      std::string names;
      for (const auto& n : rt.ModuleNames()) names += (names.empty() ? "" : ", ") + n;
      std::printf("config %s: ok (modules: %s)\n", args->config.c_str(), names.c_str());
      return;
    }
    runtime::RunOptions opt;
    opt.mode = args->lockstep ? runtime::RunOptions::Mode::kLockstep
                              : (replay ? runtime::RunOptions::Mode::kReplay : runtime::RunOptions::Mode::kLive);
    opt.replay_log = args->replay;
    opt.speed = args->speed;
    opt.replay_channels = args->replay_channels;
    opt.record_path = args->record;
    opt.duration_s = args->duration_s;
    opt.progress = !args->no_progress;
    std::atomic<bool>& stop = runtime::InstallStopSignals();
    const int rc = rt.Run(opt, stop);
    if (!args->quiet) std::printf("%s", rt.summary().table.c_str());
    std::fflush(stdout);
    if (rc != 0) throw Error(rt.summary().problem);
    cli.exit_code = 0;
  });
  RegisterToolsCli(cli);
}

}  // namespace maploc
