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
/// and optionally `sxx_m2,sxy_m2,syy_m2` (covariance; default sigma_m^2 I) and `width_m` (empty:
/// unknown); other columns are ignored. Throws maploc::Error
/// with file, line and column for malformed rows or a non positive-definite covariance.
std::vector<MapFeature> ReadFeatureCsv(const std::string& path, const Projection& projection,
                                       double default_sigma_m);

/// Writes features in the format ReadFeatureCsv reads: header `id,kind,lat_deg,lon_deg,sxx_m2,
/// sxy_m2,syy_m2,width_m,source`, then each of comment_lines as a `# ` line, then one row per
/// feature: WGS84 through projection.Reverse with 9 decimals (<= 0.5e-9 deg, under 0.06 mm),
/// covariance and width as the shortest decimal that reads back exactly (width empty when
/// unknown), source[i] (empty when source is shorter). Throws maploc::Error naming the file when
/// it cannot be written, or a kind or source holds a comma or a line break.
void WriteFeatureCsv(const std::string& path, const std::vector<MapFeature>& features, const Projection& projection,
                     const std::vector<std::string>& comment_lines, const std::vector<std::string>& source = {});

}  // namespace maploc::map
