#pragma once
// Internal declarations shared by the mcl CLI sources (scenario, eval, benchmarks, plots).
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "maploc/common/build_paths.hpp"
#include "maploc/common/data_dir.hpp"
#include "maploc/eval/plot.hpp"
#include "maploc/runtime/cli.hpp"
#include "mcl_node.hpp"
#include "maploc/runtime/config.hpp"

namespace maploc {
namespace map { class Map; }
namespace mcl {

struct ScenarioParams;

void AddScenarioOptions(CLI::App* cmd, ScenarioParams* p, std::string* vo);
void RegisterEvalCli(cli::Cli& cli);
/// The mcl instances `maploc eval` scores, in order: the config's filter, the other filter
/// (--mode both), the UGD baseline (mono).
struct EvalInstances {
  std::string main;                    // the config's (first) mcl instance
  std::string ugd;                     // the UGD baseline's instance ("" = none)
  std::string ugd_of;                  // the road instance it copies
  std::vector<std::string> names, filters, channels, labels;  // instance, road|pathmap, pose channel, table name
  int ugd_index = -1;
};
struct EvalConfigRequest {
  std::string config_path, mode;  // mode: "" (the config's filter), road, pathmap or both
  std::string osm, features_csv;  // the drive's map and the scenario's features ("" = the OSM's)
  uint64_t seed = 1;
  bool mono = false, ugd = true;
  std::vector<std::string> params;  // --param
  // --init-pose: every mcl instance starts from this pose (modules.<m>.init_pose).
  bool init_pose = false;
  double init_x = 0, init_y = 0, init_heading_deg = 0, init_sigma_m = 0, init_heading_sigma_deg = 0;
};
struct EvalConfig {
  std::string file;
  runtime::ConfigNode cfg;             // overrides applied, nothing read yet
  std::vector<std::string> overrides;  // what eval set, then --param
  EvalInstances instances;
  double scale_window_m = 100.0;       // the main filter's window_length_m (mono scale reference)
  std::string pathmap_engine = "window";
};
/// The setup's config set to the drive (osm, seed and features of every mcl instance, the graph's
/// osm / features), the instances compared (eval_config.cpp), then --param. Throws maploc::Error.
EvalConfig BuildEvalConfig(const EvalConfigRequest& request);
/// `--param` of eval as config overrides: a config path (modules..., bus...) as is, and a key of
/// the road instance the UGD baseline copies (ugd_of) also for the baseline; the short form road.KEY=V / pathmap.KEY=V for
/// every instance running that filter. Throws maploc::Error for anything else.
std::vector<std::string> RouteEvalParams(const std::vector<std::string>& params, const EvalInstances& instances);
void RegisterBenchCli(cli::Cli& cli);
// Plots: the evaluator library's plotter.
using eval::PlotSeries;
using eval::Series;

}  // namespace mcl
}  // namespace maploc
