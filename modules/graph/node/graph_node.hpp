#pragma once
// The graph node adapter (graph_node.cpp), registered as module type "graph".
#include <string>
#include <vector>

#include "maploc/graph/builder.hpp"

namespace maploc::graph {

/// Registers the "graph" module type with the runtime.
void RegisterGraphNode();

/// Map features from a CSV file: id,x,y,cov_xx,cov_xy,cov_yy,cov_known (map frame, m, m^2;
/// cov_known 1 = surveyed: a landmark matched to it becomes a fixed node). Lines starting with
/// '#' or "id" are skipped. Throws maploc::Error naming file and line.
std::vector<MapFeature> ReadFeatureCsv(const std::string& path);

/// The node's `features_csv`: the format above when the header starts with "id,x,y,", else the
/// map module's feature CSV (map::ReadFeatureCsv: id,kind,lat_deg,lon_deg|x_m,y_m[,sxx_m2,..]),
/// projected with the map compiled from osm_path (default MapParams, the projection the mcl
/// node uses; osm_path is then required). cov_known applies to the map-module format. Throws
/// maploc::Error naming the file.
std::vector<MapFeature> LoadFeatures(const std::string& path, const std::string& osm_path, bool cov_known);

}  // namespace maploc::graph
