#include "maploc/mcl/pathmap/pathmap_window_filter.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "maploc/common/error.hpp"
#include "maploc/mcl/pathmap/pathmap_filter.hpp"

namespace maploc::pathmap {

bool PathMapWindowParams::Validate(std::string* error) const {
  if (!road.Validate(error) || !measurement.Validate(error) || !index.Validate(error)) return false;
  const std::string e = params::Check(*this);
  if (e.empty()) return true;
  if (error) *error = "pathmap " + e;
  return false;
}

PathMapWindowFilter::PathMapWindowFilter(const PathMapWindowParams& params, std::shared_ptr<const PathMapIndex> map,
                                         const mcl::RoadField& field, std::shared_ptr<const void> keep_alive)
    : params_(params), map_(std::move(map)), keep_alive_(std::move(keep_alive)), road_(params.road, field) {
  std::string err;
  if (!params_.Validate(&err)) throw Error(err);
  if (!map_) throw Error("pathmap filter: no Path-Map index");
  landmarks_.reserve(256);
  scratch_.Reserve(256, params_.measurement.knn);
  road_.SetParticleLikelihood(this);
}

bool PathMapWindowFilter::AddLogLikelihood(const mcl::FilterInput& in, const float* x, const float* y,
                                           const float* heading, size_t n, double* log_w) {
  if (!in.has_landmarks || in.landmarks.empty()) return false;
  SelectLandmarks(in.landmarks, params_.min_landmark_existence, &landmarks_, &landmarks_used_, &landmarks_rejected_);
  if (landmarks_.empty()) return false;
  // Paper B's landmark likelihood on each particle's current pose; a particle whose node owns
  // no feature (or that is off the Path-Map) associates nothing and gets n LogMiss, the same
  // constant as every other unexplained landmark.
  double best = -std::numeric_limits<double>::infinity();
  size_t best_assoc = 0;
  const int32_t no_limit = static_cast<int32_t>(landmarks_.size());
  for (size_t i = 0; i < n; ++i) {
    const SE2 pose(x[i], y[i], heading[i]);
    int32_t limit = no_limit;
    if (params_.node_feature_limit) {
      const PathMatch m = map_->Nearest(pose.x, pose.y, pose.theta);
      limit = m.found ? map_->NodeFeatureCount(m.node) : 0;
    }
    size_t assoc = 0;
    const double lw = LandmarkLogLikelihood(pose, landmarks_.data(), landmarks_.size(), limit, *map_,
                                            params_.measurement, &scratch_, &assoc);
    if (!std::isfinite(lw)) continue;  // never expected: the particle keeps its weight
    log_w[i] += lw;
    if (lw > best) {
      best = lw;
      best_assoc = assoc;
    }
  }
  ++landmark_steps_;
  associated_ += static_cast<int64_t>(best_assoc);
  return true;
}

mcl::FilterOutput PathMapWindowFilter::Update(const mcl::FilterInput& in) {
  mcl::FilterOutput out = road_.Update(in);
  out.counters.landmarks_used = landmarks_used_;
  out.counters.landmarks_rejected = landmarks_rejected_;
  out.counters.extra.push_back({"landmark_steps", landmark_steps_});
  out.counters.extra.push_back({"landmarks_associated", associated_});
  return out;
}

}  // namespace maploc::pathmap
