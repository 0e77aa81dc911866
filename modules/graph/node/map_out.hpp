#pragma once
// The enriched map as a feature CSV (map::WriteFeatureCsv): written by the graph node at Finish
// (`map_out`) and by `maploc graph-map` from a recorded MAP_UPDATE stream.
#include <string>
#include <vector>

#include "maploc/graph/enrich.hpp"
#include "maploc/map/map.hpp"
#include "maploc/map/projection.hpp"

namespace maploc::graph {

/// EnrichMap(given, landmarks, params) written to path with projection (WGS84), the `source`
/// column and comment lines naming where the features come from (given_path, what was matched,
/// added, dropped, the covariance floor). A `# simulated` line of given_path is carried over, and
/// `note` (when not empty) becomes a comment line of its own. Throws maploc::Error naming the file.
EnrichSummary WriteEnrichedMap(const std::string& path, const std::vector<MapFeature>& given,
                               const std::string& given_path, const std::vector<LandmarkEstimate>& landmarks,
                               const EnrichParams& params, const map::Projection& projection,
                               const std::string& note);

/// The projection of the map compiled from osm_path (relative paths as LoadFeatures resolves
/// them) with map_params: the frame of MAP_UPDATE when map_params are the mcl node's. Throws maploc::Error naming the file.
map::Projection ProjectionOfOsm(const std::string& osm_path, const map::MapParams& map_params);

}  // namespace maploc::graph
