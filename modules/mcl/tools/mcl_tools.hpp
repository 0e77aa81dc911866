#pragma once
// Internal declarations shared by the mcl CLI sources (scenario, eval, benchmarks, plots).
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
/// `maploc eval --param` routing (eval.cpp): "road.K=V" -> the road filter(s) only, "pathmap.K=V"
/// -> the pathmap filter only, "K=V" -> every filter of the run. Returns the keys for `filter`
/// ("road" or "pathmap") with the prefix removed.
std::map<std::string, std::string> RouteFilterParams(const std::map<std::string, std::string>& all,
                                                     const std::string& filter);
/// The K=V pairs of `--param` (key paths: "num_particles", "window.measurement.gate_chi2") as a
/// config section, so they go through the same archive as a YAML file (runtime::ReadParams);
/// `source` names it in messages. Throws maploc::Error on a malformed path.
runtime::ConfigNode ParamNode(const std::map<std::string, std::string>& kv, const std::string& source);
void RegisterBenchCli(cli::Cli& cli);
// Plots: the evaluator library's plotter.
using eval::PlotSeries;
using eval::Series;

}  // namespace mcl
}  // namespace maploc
