#pragma once
// Sparse point map features (trees, poles, lamps, signs, ...) with a position covariance, from
// OSM point nodes or a CSV.
#include <string>
#include <vector>

#include "maploc/common/map_feature.hpp"
#include "maploc/map/osm.hpp"
#include "maploc/map/projection.hpp"

namespace maploc::map {

// The feature type and its kd-tree are common's (maploc/common/map_feature.hpp); the map module
// reads them from OSM and CSV.
using maploc::FeatureIndex;
using maploc::FeatureNeighbour;
using maploc::MapFeature;

/// OSM point features projected, with the isotropic covariance sigma^2 I.
std::vector<MapFeature> FeaturesFromOsm(const OsmExtract& extract, const Projection& projection,
                                        double sigma_m);

/// CSV with a header naming its columns: `id,kind` plus either `lat_deg,lon_deg` or `x_m,y_m`,
/// and optionally `sxx_m2,sxy_m2,syy_m2` (covariance; default sigma_m^2 I). Throws maploc::Error
/// with file, line and column for malformed rows or a non positive-definite covariance.
std::vector<MapFeature> ReadFeatureCsv(const std::string& path, const Projection& projection,
                                       double default_sigma_m);

}  // namespace maploc::map
