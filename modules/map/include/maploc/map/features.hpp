#pragma once
// Sparse point map features (trees, poles, lamps, signs, ...) with a position covariance, in a
// nanoflann 2-D kd-tree (paper B: "the kd-Tree structure of our Path-Map is utilized with a
// simple 2D Euclidean distance metric").
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "maploc/map/osm.hpp"
#include "maploc/map/projection.hpp"

namespace maploc::map {

struct MapFeature {
  int64_t id = 0;                 // OSM node id, or the CSV's id
  std::string kind;               // e.g. "highway=street_lamp"
  Eigen::Vector2d p_map = Eigen::Vector2d::Zero();           // [m]
  Eigen::Matrix2d cov_m2 = Eigen::Matrix2d::Identity() * 4.0;  // position covariance [m^2]
  int path_node = -1;             // owning Path-Map node, -1 = none
};

/// OSM point features projected, with the isotropic covariance sigma^2 I.
std::vector<MapFeature> FeaturesFromOsm(const OsmExtract& extract, const Projection& projection,
                                        double sigma_m);

/// CSV with a header naming its columns: `id,kind` plus either `lat_deg,lon_deg` or `x_m,y_m`,
/// and optionally `sxx_m2,sxy_m2,syy_m2` (covariance; default sigma_m^2 I). Throws maploc::Error
/// with file, line and column for malformed rows or a non positive-definite covariance.
std::vector<MapFeature> ReadFeatureCsv(const std::string& path, const Projection& projection,
                                       double default_sigma_m);

struct FeatureNeighbour {
  int index = -1;          // into features()
  double distance_m = 0.0;
};

class FeatureIndex {
 public:
  FeatureIndex();
  explicit FeatureIndex(std::vector<MapFeature> features);
  const std::vector<MapFeature>& features() const { return features_; }
  size_t size() const { return features_.size(); }
  /// All features within radius_m of p_map, nearest first.
  std::vector<FeatureNeighbour> WithinRadius(const Eigen::Vector2d& p_map, double radius_m) const;
  /// Nearest feature (index -1 when empty).
  FeatureNeighbour Nearest(const Eigen::Vector2d& p_map) const;
  /// The k nearest, nearest first.
  std::vector<FeatureNeighbour> KNearest(const Eigen::Vector2d& p_map, size_t k) const;

 private:
  struct Tree;
  std::vector<MapFeature> features_;
  std::shared_ptr<const Tree> tree_;
};

}  // namespace maploc::map
