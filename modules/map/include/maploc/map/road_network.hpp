#pragma once
// The road graph in the map frame (x east, y north [m]): nodes = OSM nodes of drivable ways,
// segments = consecutive node pairs of a way (straight pieces of the centre-line), ways with
// their oneway / lanes / width tags. Exact nearest-segment queries use a uniform bucket grid.
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "maploc/map/osm.hpp"
#include "maploc/map/projection.hpp"

namespace maploc::map {

struct RoadNode {
  int64_t osm_id = 0;
  Eigen::Vector2d p_map = Eigen::Vector2d::Zero();  // [m]
};

struct RoadWay {
  int64_t osm_id = 0;
  std::string highway, name;
  Oneway oneway = Oneway::kNo;
  int lanes = 0;              // 0 = not tagged
  double width_m = 0.0;       // 0 = not tagged [m]
  double half_width_m = 0.0;  // [m]
  int first_segment = 0;      // segments [first_segment, first_segment + num_segments)
  int num_segments = 0;
};

struct RoadSegment {
  int node_a = 0, node_b = 0;  // indices into nodes(); the way's node order is a -> b
  int way = 0;                 // index into ways()
  Eigen::Vector2d p_a = Eigen::Vector2d::Zero(), p_b = Eigen::Vector2d::Zero();  // [m]
  Eigen::Vector2d tangent = Eigen::Vector2d::UnitX();  // unit vector a -> b
  double heading_rad = 0.0;    // atan2 of tangent, CCW from east (x axis)
  double length_m = 0.0;
};

/// Paper B's heading-aware association metric (Burger et al. IROS 2019, §III-C):
///   metric = sqrt(d_m^2 + (weight_m_per_deg * dpsi_deg)^2),
/// d_m the distance to the (clamped) segment, dpsi the heading difference in degrees, wrapped.
struct HeadingMetric {
  double weight_m_per_deg = 1.0;  // metres that one degree of heading error costs [m/deg]
  bool respect_oneway = true;     // two-way roads accept both directions, oneways only theirs
};

struct SegmentHit {
  int segment = -1;                // -1 when the network is empty
  double distance_m = std::numeric_limits<double>::infinity();  // to the clamped segment
  double t = 0.0;                  // closest point = p_a + t (p_b - p_a), t in [0, 1]
  Eigen::Vector2d closest_map = Eigen::Vector2d::Zero();
  double travel_heading_rad = 0.0;  // direction of travel chosen on the segment (heading query)
  double heading_error_rad = 0.0;   // wrap(query heading - travel heading); 0 without heading
  double metric = std::numeric_limits<double>::infinity();  // = distance_m without heading
  bool valid() const { return segment >= 0; }
};

/// Distance from p to segment [a, b], with the clamped parameter t in [0, 1].
inline double PointSegmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a,
                                   const Eigen::Vector2d& b, double* t_out = nullptr) {
  const Eigen::Vector2d ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0.0 ? (p - a).dot(ab) / len2 : 0.0;
  t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
  if (t_out) *t_out = t;
  return (a + t * ab - p).norm();
}

class RoadNetwork {
 public:
  RoadNetwork() = default;
  /// Projects the extract's ways; consecutive duplicate nodes (zero-length segments) are dropped.
  static RoadNetwork Build(const OsmExtract& extract, const Projection& projection);
  /// From already projected polylines (tests, synthetic maps). Every way needs >= 2 points.
  struct PolylineWay {
    std::vector<Eigen::Vector2d> points_map;
    Oneway oneway = Oneway::kNo;
    std::string highway = "residential";
    double half_width_m = 3.0;
  };
  static RoadNetwork FromPolylines(const std::vector<PolylineWay>& ways);

  const std::vector<RoadNode>& nodes() const { return nodes_; }
  const std::vector<RoadWay>& ways() const { return ways_; }
  const std::vector<RoadSegment>& segments() const { return segments_; }
  /// Segments touching node i (both directions).
  const std::vector<int>& SegmentsAtNode(int node) const { return node_segments_[node]; }
  bool empty() const { return segments_.empty(); }
  double TotalLengthM() const;
  /// Bounding box of all nodes [m].
  Eigen::Vector2d min_map() const { return min_map_; }
  Eigen::Vector2d max_map() const { return max_map_; }

  /// Exact nearest centre-line segment (Euclidean).
  SegmentHit NearestSegment(const Eigen::Vector2d& p_map) const;
  /// Nearest segment under the heading-aware metric; travel_heading_rad is the segment direction
  /// (or its reverse for two-way roads) closest to heading_rad.
  SegmentHit NearestSegment(const Eigen::Vector2d& p_map, double heading_rad,
                            const HeadingMetric& metric) const;

  /// Rebuilds the bucket index (after deserialisation).
  void BuildIndex();

  // Raw access for the cache (map_cache.cpp); keep nodes/ways/segments consistent.
  std::vector<RoadNode>& mutable_nodes() { return nodes_; }
  std::vector<RoadWay>& mutable_ways() { return ways_; }
  std::vector<RoadSegment>& mutable_segments() { return segments_; }

 private:
  template <typename CostFn>
  SegmentHit Search(const Eigen::Vector2d& p_map, double lower_bound_slack, CostFn cost) const;

  std::vector<RoadNode> nodes_;
  std::vector<RoadWay> ways_;
  std::vector<RoadSegment> segments_;
  std::vector<std::vector<int>> node_segments_;
  Eigen::Vector2d min_map_ = Eigen::Vector2d::Zero(), max_map_ = Eigen::Vector2d::Zero();
  // Bucket grid: every segment is listed in each bucket its bounding box overlaps.
  double bucket_m_ = 25.0;
  int bw_ = 0, bh_ = 0;
  Eigen::Vector2d bucket_origin_ = Eigen::Vector2d::Zero();
  std::vector<int> bucket_start_, bucket_items_;  // CSR layout, bw_*bh_+1 starts
};

}  // namespace maploc::map
