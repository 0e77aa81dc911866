#pragma once
// The Path-Map as the Path-Map MCL (paper B, Burger et al. IROS 2019, Sec. III) consumes it, and
// the spatial index the measurement model queries per particle.
//
// PathMapData is a plain description (ordered oriented nodes in chains + sparse point features).
// It is deliberately this module's own thin type: the map module's Path-Map is converted into it
// by one adapter function (path_map_adapter.hpp), so the filter does not depend on how the map
// module stores or compiles its data.
//
// PathMapIndex adds what the filter needs per particle and trajectory pose, all O(1)-ish:
//  - the heading-aware nearest path segment (paper B, text after eq. 8: argmin over Path-Map
//    poses of sqrt(dx^2 + dy^2 + dpsi_deg^2), which avoids matching a closer pose of the opposite
//    direction), through a uniform grid of candidate segments per cell;
//  - k-nearest sparse map features through common's FeatureIndex (nanoflann kd-tree, 2-D
//    Euclidean, as the paper);
//  - the number of features owned by each node (limit of the greedy association);
//  - arc-length sampling of the path (uniform initialization along the Path-Map).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "maploc/common/params.hpp"
#include "maploc/common/map_feature.hpp"
#include "maploc/common/se2.hpp"

namespace maploc::pathmap {

struct PathNode {
  double x = 0.0;            // map frame [m]
  double y = 0.0;            // map frame [m]
  double heading_rad = 0.0;  // driving direction along the path [rad]
  int32_t next = -1;         // index of the following node on the same chain, -1 at a chain end
};

struct PathMapData {
  std::vector<PathNode> nodes;
  /// Common's MapFeature; the filter reads p_map, cov_m2, class_id and width_m.
  std::vector<MapFeature> features;
  /// Features owned by each node (the Path-Map tuple m_j = (p_j, l_1..l_k) of paper B). Either
  /// empty (then computed as the features within PathIndexParams::node_feature_radius_m) or one
  /// list per node.
  std::vector<std::vector<int32_t>> node_features;

  /// Finite coordinates, valid `next` links, positive-definite feature covariances.
  bool Validate(std::string* error) const;
};

struct PathIndexParams {
  double cell_m = 2.0;            // grid cell of the segment index [m]
  double search_radius_m = 12.0;  // segments farther than this are "not found" [m] (>= the distance truncation)
  /// Weight of the heading difference in the nearest-segment metric [m per deg]. Paper B adds
  /// the heading difference in degrees to the metric distance, i.e. 1 m per degree.
  double heading_weight_m_per_deg = 1.0;
  /// Node-feature ownership radius when PathMapData::node_features is empty [m] (sensor range).
  double node_feature_radius_m = 30.0;
  /// Collinear runs of nodes are merged into one index segment when every node lies within this
  /// of the chord [m]; 0 keeps one segment per node pair.
  double simplify_tolerance_m = 0.05;

  template <typename A>
  void Serialize(A* a) {
    using namespace params;
    a->Visit("cell_m", &cell_m, "m", "grid cell of the segment index", Positive());
    a->Visit("search_radius_m", &search_radius_m, "m", "segments farther than this are not found", Positive());
    a->Visit("heading_weight_m_per_deg", &heading_weight_m_per_deg, "m/deg", "heading term of the nearest-segment metric",
             NonNegative());
    a->Visit("node_feature_radius_m", &node_feature_radius_m, "m", "node-feature ownership radius", NonNegative());
    a->Visit("simplify_tolerance_m", &simplify_tolerance_m, "m", "collinear nodes merged within this of the chord",
             NonNegative());
  }
  bool Validate(std::string* error) const;
};

/// Result of a nearest-segment query.
struct PathMatch {
  bool found = false;
  int32_t segment = -1;     // index into PathMapIndex segments
  int32_t node = -1;        // the segment end node nearer to the foot point
  double foot_x = 0.0;      // closest point on the segment [m]
  double foot_y = 0.0;
  double heading_rad = 0.0;  // segment direction [rad]
  double distance_m = 0.0;   // Euclidean distance to the (clamped) foot point [m]
  double metric = 0.0;       // distance^2 + (w * dpsi_deg)^2 [m^2]
};

class PathMapIndex {
 public:
  /// Builds the index; throws maploc::Error when the data or the parameters are invalid or the
  /// map has no segment.
  PathMapIndex(PathMapData data, const PathIndexParams& params);
  ~PathMapIndex();
  PathMapIndex(const PathMapIndex&) = delete;
  PathMapIndex& operator=(const PathMapIndex&) = delete;

  /// Heading-aware nearest segment (paper B). Only segments within search_radius_m are
  /// candidates; found == false otherwise (also outside the indexed area or for NaN input).
  PathMatch Nearest(double x, double y, double heading_rad) const;
  /// Nearest segment ignoring the heading (used when the heading is unknown, e.g. GNSS init).
  PathMatch NearestPosition(double x, double y) const;

  /// k nearest features of (x, y); writes up to k indices and squared distances [m^2], returns
  /// how many were written.
  size_t NearestFeatures(double x, double y, size_t k, int32_t* indices, double* dist2) const;

  int32_t NodeFeatureCount(int32_t node) const {
    return node >= 0 && node < static_cast<int32_t>(node_feature_count_.size())
               ? node_feature_count_[node] : 0;
  }

  /// Total length of all segments [m] and the pose at arc length s in [0, total) (segments in
  /// index order); heading along the segment.
  double total_length_m() const { return total_length_m_; }
  SE2 PoseAtArcLength(double s) const;

  const PathMapData& data() const { return data_; }
  const PathIndexParams& params() const { return params_; }
  /// Index segments (after merging collinear runs).
  size_t num_segments() const { return segments_.size(); }

 private:
  struct Segment {
    double ax, ay;    // start [m]
    double ux, uy;    // unit direction
    double length_m;  // [m]
    double heading_rad;
    int32_t node_a, node_b;
    int32_t node_begin, node_end;  // original nodes of this (merged) segment in seg_nodes_
  };
  struct SegNode {
    double t;  // arc length along the segment [m]
    int32_t node;
  };
  void BuildSegments();
  template <bool kUseHeading>
  PathMatch NearestImpl(double x, double y, double heading_rad) const;

  PathMapData data_;
  PathIndexParams params_;
  std::vector<Segment> segments_;
  std::vector<SegNode> seg_nodes_;
  std::vector<double> cumulative_length_m_;  // at each segment's start
  double total_length_m_ = 0.0;
  // Uniform grid: cell (i, j) lists the segments within search_radius_m of any point of the cell
  // (CSR layout: cell_begin_[c] .. cell_begin_[c + 1] into cell_segments_).
  double grid_x0_ = 0.0, grid_y0_ = 0.0;
  int32_t grid_w_ = 0, grid_h_ = 0;
  std::vector<uint32_t> cell_begin_;
  std::vector<int32_t> cell_segments_;
  std::vector<float> cell_lower_bound2_;  // per entry: squared distance lower bound [m^2], ascending per cell
  std::vector<int32_t> node_feature_count_;
  FeatureIndex feature_index_;  // over data_.features, same indices
};

}  // namespace maploc::pathmap
