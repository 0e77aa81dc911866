#pragma once
// The one sparse map feature type (trees, poles, lamps, signs, ...) and its spatial index: a
// nanoflann 2-D kd-tree (paper B: "the kd-Tree structure of our Path-Map is utilized with a
// simple 2D Euclidean distance metric"). The map module fills it from OSM or a CSV, the Path-Map
// MCL matches landmarks against it per particle, the graph associates landmarks with it.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace maploc {

struct MapFeature {
  int64_t id = 0;                 // OSM node id, or the CSV's id
  std::string kind;               // e.g. "highway=street_lamp"
  Eigen::Vector2d p_map = Eigen::Vector2d::Zero();           // [m]
  Eigen::Matrix2d cov_m2 = Eigen::Matrix2d::Identity() * 4.0;  // position covariance [m^2]
  int path_node = -1;             // owning Path-Map node, -1 = none
  int8_t class_id = 0;            // landmark_obs_t.CLASS_* (0 = unknown)
  double width_m = -1.0;          // expected dimension (pole/trunk diameter, sign width) [m], <= 0 unknown
  bool cov_known = false;         // surveyed position: a landmark matched to it may be fixed on it
};

struct FeatureNeighbour {
  int index = -1;          // into features()
  double distance_m = 0.0;
};

/// Immutable kd-tree over a copy of the features; copies share the tree.
class FeatureIndex {
 public:
  FeatureIndex();
  explicit FeatureIndex(std::vector<MapFeature> features);
  const std::vector<MapFeature>& features() const { return features_; }
  size_t size() const { return features_.size(); }
  bool empty() const { return features_.empty(); }
  /// All features with distance < radius_m of p_map, nearest first.
  std::vector<FeatureNeighbour> WithinRadius(const Eigen::Vector2d& p_map, double radius_m) const;
  /// How many features lie within distance < radius_m of p_map.
  size_t CountWithinRadius(const Eigen::Vector2d& p_map, double radius_m) const;
  /// Nearest feature (index -1 when empty).
  FeatureNeighbour Nearest(const Eigen::Vector2d& p_map) const;
  /// The k nearest, nearest first.
  std::vector<FeatureNeighbour> KNearest(const Eigen::Vector2d& p_map, size_t k) const;
  /// The k nearest without allocating (per-particle use): writes up to k indices and squared
  /// distances [m^2] (buffers of k entries), nearest first; returns how many were written.
  size_t KNearest(const Eigen::Vector2d& p_map, size_t k, uint32_t* indices, double* dist2_m2) const;

 private:
  struct Tree;
  std::vector<MapFeature> features_;
  std::shared_ptr<const Tree> tree_;
};

}  // namespace maploc
