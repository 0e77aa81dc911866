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

}  // namespace maploc::graph
