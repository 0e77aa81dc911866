#include "map_out.hpp"

#include <fstream>

#include "maploc/common/build_paths.hpp"
#include "maploc/common/data_dir.hpp"
#include "maploc/common/error.hpp"
#include "maploc/common/strings.hpp"
#include "maploc/map/features.hpp"

namespace maploc::graph {
namespace {

// The "# simulated ..." comment among the first lines of a feature CSV, or "".
std::string SimulatedLine(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  for (int i = 0; i < 5 && std::getline(in, line); ++i)
    if (!line.empty() && line[0] == '#' && line.find("simulated") != std::string::npos) return line;
  return "";
}

}  // namespace

EnrichSummary WriteEnrichedMap(const std::string& path, const std::vector<MapFeature>& given,
                               const std::string& given_path, const std::vector<LandmarkEstimate>& landmarks,
                               const EnrichParams& params, const map::Projection& projection,
                               const std::string& note) {
  EnrichSummary s;
  const std::vector<EnrichedFeature> enriched = EnrichMap(given, landmarks, params, &s);
  std::vector<MapFeature> features;
  std::vector<std::string> source;
  for (const EnrichedFeature& e : enriched) {
    features.push_back(e.feature);
    source.push_back(FeatureSourceName(e.source));
  }
  std::vector<std::string> comments;
  const std::string simulated = given_path.empty() ? "" : SimulatedLine(given_path);
  if (!simulated.empty()) comments.push_back("simulated: enriched from " + given_path + " (" + simulated.substr(1) + ")");
  if (!note.empty()) comments.push_back(note);
  comments.push_back("maploc graph map: " + std::to_string(s.given) + " given features (" +
                     (given_path.empty() ? std::string("none") : given_path) + "), " + std::to_string(s.matched) +
                     " matched and updated from their landmarks, " + std::to_string(s.added) + " new landmarks; " +
                     "not saved: " + std::to_string(s.dropped_wide) + " wider than max_new_sigma_m " +
                     ShortestText(params.max_new_sigma_m) + " m, " + std::to_string(s.dropped_duplicate) +
                     " duplicates, " + std::to_string(s.dropped_invalid) + " invalid");
  comments.push_back("source: map = given, not matched (unchanged); map+graph = given, position and covariance "
                     "from the matched landmark; graph = new landmark (optimised position, marginal covariance + " +
                     ShortestText(params.min_sigma_m) + "^2 I m^2; self-registered, not surveyed)");
  map::WriteFeatureCsv(path, features, projection, comments, source);
  return s;
}

map::Projection ProjectionOfOsm(const std::string& osm_path, const map::MapParams& map_params) {
  return map::Map::Compile(ResolveSharedDataPath(MAPLOC_SOURCE_DIR, osm_path), map_params).projection();
}

}  // namespace maploc::graph
