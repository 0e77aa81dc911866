#pragma once
// The one place where the map module's Path-Map meets this filter: conversion of
// maploc::map::PathMap (nodes + attached OSM point features) into PathMapData, and the
// construction of a Path-Map from the OSM road route of a drive.
//
// Road route (the Path-Map comes from the OSM road route, not from the RTK track): each fix of a
// drive's GNSS track is replaced by its heading-aware nearest point on the OSM centre-lines
// (map::RoadNetwork::NearestSegment, paper B metric), so the Path-Map geometry is OSM's; the
// track only says which roads the route takes and in which direction.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "maploc/map/map.hpp"
#include "maploc/mcl/pathmap/path_map.hpp"

namespace maploc::pathmap {

/// landmark_obs_t.CLASS_* of an OSM feature kind ("highway=street_lamp" -> pole, ...).
int8_t ClassFromKind(const std::string& kind);

/// Converts the nodes (one chain) and features of a map::PathMap. node_features is left empty:
/// the index then gives each node the features within node_feature_radius_m (sensor range).
PathMapData FromMapPathMap(const map::PathMap& path);

struct RouteParams {
  double max_snap_m = 15.0;       // fixes farther than this from any centre-line are dropped [m]
  double heading_baseline_m = 5.0;  // track heading from fixes this far apart [m]
  double node_spacing_m = 1.0;    // Path-Map node spacing [m]
  double feature_attach_radius_m = 30.0;  // [m]
  /// Two-way roads: the route is shifted this far right of the centre-line (right-hand traffic,
  /// centre of the right lane); 0 keeps the centre-line [m].
  double lane_offset_m = 0.0;

  template <typename A>
  void Serialize(A* a) {
    using namespace params;
    a->Visit("max_snap_m", &max_snap_m, "m", "fixes farther than this from any centre-line are dropped", Positive());
    a->Visit("heading_baseline_m", &heading_baseline_m, "m", "track heading from fixes this far apart", Positive());
    a->Visit("node_spacing_m", &node_spacing_m, "m", "Path-Map node spacing", Positive());
    a->Visit("feature_attach_radius_m", &feature_attach_radius_m, "m", "map features attached within this of the route",
             NonNegative());
    a->Visit("lane_offset_m", &lane_offset_m, "m", "route shifted this far right of two-way centre-lines (0 = off)");
  }
};

/// Track fixes (map frame) snapped onto the road network's centre-lines.
std::vector<Eigen::Vector2d> SnapTrackToRoads(const map::RoadNetwork& roads,
                                              const std::vector<Eigen::Vector2d>& track_map,
                                              const RouteParams& params, size_t* num_dropped = nullptr);

/// Path-Map of the OSM road route of a drive, with the map's point features attached (or
/// `features` when given, e.g. from a feature CSV). Throws maploc::Error when fewer than two
/// fixes snap onto a road.
map::PathMap RoutePathMap(const map::Map& map, const std::vector<Eigen::Vector2d>& track_map,
                          const RouteParams& params, const std::vector<map::MapFeature>* features = nullptr);

/// The `width_m` column of a feature CSV (map::ReadFeatureCsv format), one value per data row in
/// file order, -1 where absent; empty when the header has no width_m. Throws maploc::Error when
/// the file cannot be read or the row count differs from `expected_rows`.
std::vector<double> ReadFeatureWidths(const std::string& path, size_t expected_rows);

}  // namespace maploc::pathmap
