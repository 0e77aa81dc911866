#pragma once
// Internal declarations shared by the mcl CLI sources (scenario, eval, benchmarks, plots).
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "maploc/runtime/cli.hpp"
#include "maploc/runtime/config.hpp"

namespace maploc {
namespace map { class Map; }
namespace mcl {

struct ScenarioParams;

/// <project>/../shared/data (or the worktree variant), canonical when it exists.
std::string DefaultDataDir();
/// Map::LoadOrCompile with default MapParams and the cache in <build>/map-cache.
std::shared_ptr<const map::Map> LoadMapCached(const std::string& osm);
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
/// Registers the `mcl` runtime module (mcl_node.cpp).
void RegisterMclModule();

// ---- minimal OpenCV line plots ----
struct Series {
  std::string label;
  std::vector<double> x, y;
  cv::Scalar color;
  bool points = false;  // dots instead of a polyline
  int thickness = 2;
};
/// An x/y plot with axes, ticks, title and legend, written as PNG. Throws maploc::Error.
void PlotSeries(const std::string& png, const std::string& title, const std::string& xlabel,
                const std::string& ylabel, const std::vector<Series>& series, bool equal_axes = false,
                const cv::Mat* background = nullptr, double bg_x0 = 0, double bg_y0 = 0,
                double bg_res = 1);

}  // namespace mcl
}  // namespace maploc
