#pragma once
// Path-Map of paper B (Burger, Naujoks, Wuensche, IROS 2019): ordered oriented nodes
// n_j = (x_j, y_j, psi_j) at a fixed spacing along a recorded GNSS track or a route through the
// road graph; each node owns the sparse features nearest to it. Segment j joins nodes j, j+1 and
// has heading psi_j. Nearest-segment queries use paper B's heading-aware metric
//   argmin_j sqrt((p_x - t_x)^2 + (p_y - t_y)^2 + deg(psi_p - psi_t)^2)
// (here with the perpendicular distance to the clamped segment, weight HeadingMetric), found
// exactly with a 4-D kd-tree on (x, y, c cos psi, c sin psi): the chord c*2 sin(dpsi/2) never
// exceeds the arc c*dpsi, so the 4-D distance is a lower bound used to prune.
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "maploc/common/params.hpp"
#include "maploc/common/se2.hpp"
#include "maploc/map/features.hpp"
#include "maploc/map/road_network.hpp"

namespace maploc::map {

struct PathNode {
  Eigen::Vector2d p_map = Eigen::Vector2d::Zero();  // [m]
  double heading_rad = 0.0;  // direction to the next node (last node: of the previous segment)
  double s_m = 0.0;          // arc length from the first node [m]
  std::vector<int> features; // indices into PathMap::features()
};

struct PathMapParams {
  double node_spacing_m = 1.0;          // arc-length spacing of the nodes [m]
  double min_fix_spacing_m = 0.05;      // track fixes closer than this to the last are dropped [m]
  double feature_attach_radius_m = 30.0;  // a feature belongs to the nearest node within this [m]
  double heading_weight_m_per_deg = 1.0;  // paper B's metric: 1 deg of heading costs this [m/deg]
  bool Validate(std::string* error) const;

  template <typename A>
  void Serialize(A* a) {
    a->Visit("node_spacing_m", &node_spacing_m, "m", "arc-length spacing of the nodes",
             params::Range{0.01, 1000.0, true, false});
    a->Visit("min_fix_spacing_m", &min_fix_spacing_m, "m", "track fixes closer than this to the last are dropped",
             params::NonNegative());
    a->Visit("feature_attach_radius_m", &feature_attach_radius_m, "m",
             "a feature belongs to the nearest node within this", params::NonNegative());
    a->Visit("heading_weight_m_per_deg", &heading_weight_m_per_deg, "m/deg",
             "paper B's metric: 1 deg of heading costs this", params::NonNegative());
  }
};

struct PathSegmentHit {
  int segment = -1;         // nodes segment, segment + 1; -1 when the path has < 2 nodes
  double distance_m = 0.0;  // to the clamped segment [m]
  double signed_offset_m = 0.0;  // perpendicular offset, left of the path direction positive [m]
  double t = 0.0;           // along the segment, clamped to [0, 1]
  double s_m = 0.0;         // arc length of the closest point [m]
  double heading_error_rad = 0.0;  // wrap(query heading - segment heading)
  double metric = 0.0;      // sqrt(distance^2 + (w * dpsi_deg)^2)
  Eigen::Vector2d closest_map = Eigen::Vector2d::Zero();
  bool valid() const { return segment >= 0; }
};

/// GNSS track readers: a CSV with `lat_deg` and `lon_deg` columns (e.g. the KITTI GPS CSVs), or a
/// KML file's first <coordinates> (lon,lat[,alt] triples). Throw maploc::Error with file + line.
std::vector<LatLon> ReadTrackCsv(const std::string& path);
std::vector<LatLon> ReadTrackKml(const std::string& path);
/// Either of the two by extension (.kml / otherwise CSV).
std::vector<LatLon> ReadTrack(const std::string& path);

class PathMap {
 public:
  PathMap();
  /// Resamples a polyline (map frame) at params.node_spacing_m. Throws maploc::Error when the
  /// track has fewer than 2 distinct points.
  static PathMap FromTrack(const std::vector<Eigen::Vector2d>& track_map, const PathMapParams& params);
  /// Convenience: ReadTrack(path) projected with `projection`, then FromTrack.
  static PathMap FromTrackFile(const std::string& track_path, const Projection& projection,
                               const PathMapParams& params);
  /// Shortest route (Dijkstra, metres) through the road graph from the node nearest start_map to
  /// the node nearest goal_map, obeying oneway tags when respect_oneway. Throws when unreachable.
  static PathMap FromRoute(const RoadNetwork& network, const Eigen::Vector2d& start_map,
                           const Eigen::Vector2d& goal_map, const PathMapParams& params,
                           bool respect_oneway = true);

  /// Attaches features: each to its nearest node within feature_attach_radius_m (others are
  /// kept in features() with path_node = -1). Rebuilds the feature kd-tree.
  void SetFeatures(std::vector<MapFeature> features);

  const std::vector<PathNode>& nodes() const { return nodes_; }
  const PathMapParams& params() const { return params_; }
  double LengthM() const { return nodes_.empty() ? 0.0 : nodes_.back().s_m; }
  const FeatureIndex& features() const { return features_; }

  /// Nearest segment by paper B's heading-aware metric (exact; weight from the params).
  PathSegmentHit NearestSegment(const SE2& T_map_query) const;
  /// Nearest segment by distance only.
  PathSegmentHit NearestSegment(const Eigen::Vector2d& p_map) const;
  /// Features within radius_m of p_map, nearest first.
  std::vector<FeatureNeighbour> FeaturesWithin(const Eigen::Vector2d& p_map, double radius_m) const {
    return features_.WithinRadius(p_map, radius_m);
  }

 private:
  struct Tree;
  void BuildIndex();
  PathSegmentHit Evaluate(int segment, const Eigen::Vector2d& p, double heading_rad, bool use_heading,
                          double weight_m_per_deg) const;

  PathMapParams params_;
  std::vector<PathNode> nodes_;
  FeatureIndex features_;
  double max_segment_m_ = 0.0;
  std::shared_ptr<const Tree> tree_;  // 2-D (positions) and 4-D (positions + heading) kd-trees
};

}  // namespace maploc::map
