// Commands of the landmarks module: `maploc bench landmarks`; registers the `landmarks` node.
#include <memory>

#include "landmarks_bench.hpp"
#include "landmarks_node.hpp"
#include "maploc/runtime/cli.hpp"

namespace maploc {

void RegisterLandmarksCli(cli::Cli& cli) {
  landmarks::RegisterLandmarksModule();
  auto opt = std::make_shared<landmarks::BenchOptions>();
  CLI::App* b = cli.bench->add_subcommand(
      "landmarks",
      "Landmark tracker step time on simulated scans (optimal vs greedy association), with tracking "
      "quality against the simulated truth.\n"
      "Example: taskset -c 1 maploc bench landmarks --scans 2000 --repeats 5 --landmarks-in-view 50 --detections 30");
  b->add_option("--scans", opt->scans, "scans per repeat")->capture_default_str();
  b->add_option("--repeats", opt->repeats, "repeats; step times are medians over them")->capture_default_str();
  b->add_option("--landmarks-in-view", opt->landmarks_in_view, "mean landmarks inside the 30 m view")
      ->capture_default_str();
  b->add_option("--detections", opt->detections, "mean detections per scan, clutter included")
      ->capture_default_str();
  b->add_option("--clutter", opt->clutter, "mean clutter detections per scan (Poisson)")->capture_default_str();
  b->add_option("--seed", opt->seed, "simulator seed")->capture_default_str();
  b->add_option("--pin-cpu", opt->pin_cpu, "pin to this CPU (like taskset -c N); -1 = no pinning")
      ->capture_default_str();
  b->callback([opt, &cli]() { cli.exit_code = landmarks::RunLandmarksBench(*opt); });
}

}  // namespace maploc
