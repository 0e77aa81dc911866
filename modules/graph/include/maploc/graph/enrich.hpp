#pragma once
// Map enrichment (paper B §III.E, last paragraph): the back end's optimised landmarks fed back
// into the feature map, so the next drive's Path-Map and feature edges use them. Plain types:
// the node and `maploc graph-map` turn them into a feature CSV (map::WriteFeatureCsv).
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "maploc/common/map_feature.hpp"
#include "maploc/common/params.hpp"
#include "maploc/graph/builder.hpp"

namespace maploc::graph {

struct EnrichParams {
  /// Floor added to every saved landmark covariance: the marginal is conditional on the graph's
  /// linearisation and on priors whose correlation is only approximated, so it is not trusted
  /// below this [m].
  double min_sigma_m = 0.2;
  /// A new landmark whose marginal std (largest axis) exceeds this is not saved: it was seen too
  /// briefly to help a later drive, and a wide feature only crowds the association gates [m].
  double max_new_sigma_m = 1.5;
  /// Two landmarks closer than this Mahalanobis gate (sum of their covariances) are one object
  /// (a revisit starts a new track): only the better known is kept. A new landmark inside the
  /// gate of a given feature that no landmark matched is dropped likewise (the association was
  /// ambiguous, not the object new) [-].
  double duplicate_gate_chi2 = 9.21;

  template <typename A>
  void Serialize(A* a) {
    using namespace params;
    a->Visit("min_sigma_m", &min_sigma_m, "m", "floor added to each saved landmark covariance", NonNegative());
    a->Visit("max_new_sigma_m", &max_new_sigma_m, "m", "new landmarks with a wider marginal (largest std) are not saved",
             Positive());
    a->Visit("duplicate_gate_chi2", &duplicate_gate_chi2, "-",
             "landmarks within this gate of each other (or of an unmatched map feature) are one object", Positive());
  }
};

/// Where a feature of an enriched map comes from (the CSV's `source` column).
enum class FeatureSource {
  kMap,      // given, not matched in this drive: unchanged
  kMatched,  // given and matched by a landmark: position and covariance from the landmark
  kNew,      // a landmark of this drive that no feature explained
};
const char* FeatureSourceName(FeatureSource s);  // "map", "map+graph", "graph"

struct EnrichedFeature {
  MapFeature feature;
  FeatureSource source = FeatureSource::kMap;
  int32_t track_id = -1;  // the landmark's track (-1 for kMap)
};

struct EnrichSummary {
  int given = 0, matched = 0, added = 0;
  int dropped_wide = 0, dropped_duplicate = 0, dropped_invalid = 0;
};

/// The newest estimate of every landmark a drive produced, also across graph restarts (which
/// clear the builder's landmarks; the tracker keeps its ids, so a landmark rebuilt after a
/// restart replaces its older estimate).
class LandmarkAccumulator {
 public:
  void Update(const std::vector<LandmarkEstimate>& landmarks);
  std::vector<LandmarkEstimate> Landmarks() const;
  size_t size() const { return by_track_.size(); }

 private:
  std::map<int32_t, LandmarkEstimate> by_track_;
};

/// The map after a drive: `given` with matched features updated from their landmark (the
/// landmark's marginal already holds the feature's prior, so it replaces, not fuses), then the
/// unmatched landmarks as new features (ids after the largest given id, kind from class_id),
/// covariances floored by min_sigma_m, duplicates and wide landmarks dropped (EnrichParams).
std::vector<EnrichedFeature> EnrichMap(const std::vector<MapFeature>& given,
                                       const std::vector<LandmarkEstimate>& landmarks, const EnrichParams& params,
                                       EnrichSummary* summary = nullptr);

/// The feature kind written for a landmark class (landmark_obs_t.CLASS_*): "landmark=tree",
/// "landmark=pole", "landmark=sign", "landmark=traffic_light", "landmark=unknown".
std::string KindOfClass(int8_t class_id);

}  // namespace maploc::graph
