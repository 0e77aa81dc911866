#pragma once
// PathMapWindowFilter: paper B's map measurement on paper A's trajectory particles, the default
// engine of `--mode pathmap` (engine=window; engine=pose is the pose-particle PathMapMcl of
// pathmap_filter.hpp).
//
// Why: paper B's filter (pose particles, eq. 7 node pose + eq. 8 trajectory product + landmark
// likelihood) and paper A's filter (trajectory particles, chamfer window against the OSM roads)
// weigh the road route alike: eq. 8's perpendicular distances of the past poses to the Path-Map
// segments are the chamfer costs of the window against the same OSM centre-lines. What paper B
// adds is the map's sparse point features. Measured on KITTI 00/05/07/09 x seeds 1-3, the
// pose-particle filter trailed paper A's trajectory filter by 0.6-1.0 m where no feature was in
// range (00: 2.00-2.35 m against 1.13-1.40 m), because it lacks the place anchors and the VO
// heading-bias model of RoadMcl. This engine keeps RoadMcl (window, anchors, bias, mutual check,
// on/off-road, GGD scale) and adds paper B's landmark likelihood on the particles' current poses:
//   log p(z | x_i) = sum_assoc (log omega - D^2 / 2) + n_unassoc * LogMiss  (measurement.hpp)
// with the Path-Map node nearest the particle limiting the associations to its feature count.
// Without landmarks in range it is RoadMcl step for step (same seed, same random draws), so it
// cannot do worse than paper A on an input without features.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "maploc/mcl/filter.hpp"
#include "maploc/mcl/pathmap/measurement.hpp"
#include "maploc/mcl/pathmap/path_map.hpp"
#include "maploc/mcl/road_mcl.hpp"

namespace maploc::pathmap {

struct PathMapWindowParams {
  mcl::RoadMclParams road;       // paper A's filter (RoadMclParamNames)
  MeasurementParams measurement;  // landmark part: gate_chi2, knn, dimension check
  PathIndexParams index;          // Path-Map look-ups (node of each particle)
  double min_landmark_existence = 0.5;  // tracks below are ignored [0, 1]
  /// Limit the associations of a particle to the feature count of its Path-Map node (paper B);
  /// false: every landmark may associate.
  bool node_feature_limit = true;

  template <typename A>
  void Serialize(A* a) {
    using namespace params;
    a->VisitStruct("road", &road, "paper A's filter (RoadMclParams; preset: paper_a)");
    a->VisitStruct("measurement", &measurement, "landmark likelihood: gate_chi2, knn, dimension check");
    a->VisitStruct("index", &index, "Path-Map look-ups (node of each particle)");
    a->Visit("min_landmark_existence", &min_landmark_existence, "-", "tracks below are ignored", Fraction());
    a->Visit("node_feature_limit", &node_feature_limit, "-",
             "limit a particle's associations to its Path-Map node's feature count (paper B)");
  }
  bool Validate(std::string* error) const;
};

class PathMapWindowFilter : public mcl::LocalizationFilter, private mcl::ParticleLikelihood {
 public:
  /// `keep_alive` owns the memory `field` points into (the map). Throws maploc::Error on
  /// invalid params or a null index.
  PathMapWindowFilter(const PathMapWindowParams& params, std::shared_ptr<const PathMapIndex> map,
                      const mcl::RoadField& field, std::shared_ptr<const void> keep_alive);
  PathMapWindowFilter(const PathMapWindowFilter&) = delete;
  PathMapWindowFilter& operator=(const PathMapWindowFilter&) = delete;

  std::string Name() const override { return "pathmap"; }
  mcl::FilterOutput Update(const mcl::FilterInput& input) override;
  void Reset() override { road_.Reset(); }
  void GetParticles(size_t max_count, std::vector<mcl::ParticlePose>* out) const override {
    road_.GetParticles(max_count, out);
  }
  const mcl::RoadMcl& road() const { return road_; }

 private:
  bool AddLogLikelihood(const mcl::FilterInput& in, const float* x, const float* y, const float* heading, size_t n,
                        double* log_w) override;

  PathMapWindowParams params_;
  std::shared_ptr<const PathMapIndex> map_;
  std::shared_ptr<const void> keep_alive_;
  mcl::RoadMcl road_;
  std::vector<LandmarkObs> landmarks_;
  LandmarkScratch scratch_;
  int64_t landmarks_used_ = 0, landmarks_rejected_ = 0, landmark_steps_ = 0;
  int64_t associated_ = 0;  // associations of the best particle, summed over landmark steps
};

}  // namespace maploc::pathmap
