#include "maploc/mcl/pathmap/pathmap_window_filter.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "maploc/common/error.hpp"
#include "maploc/common/strings.hpp"
#include "maploc/mcl/pathmap/pathmap_filter.hpp"

namespace maploc::pathmap {
namespace {

double ParseNumber(const std::string& name, const std::string& v) {
  double d = 0.0;
  if (!ParseWholeDouble(v, &d)) throw Error("pathmap parameter " + name + ": '" + v + "' is not a number");
  return d;
}

using Setter = std::function<void(PathMapWindowParams&, const std::string&)>;
const std::map<std::string, Setter>& LandmarkSetters() {
  static const std::map<std::string, Setter> table = [] {
    std::map<std::string, Setter> t;
    t["gate_chi2"] = [](PathMapWindowParams& p, const std::string& v) { p.measurement.gate_chi2 = ParseNumber("gate_chi2", v); };
    t["knn"] = [](PathMapWindowParams& p, const std::string& v) {
      const double d = ParseNumber("knn", v);
      if (d != std::floor(d)) throw Error("pathmap parameter knn: '" + v + "' is not an integer");
      p.measurement.knn = static_cast<int>(d);
    };
    t["dimension_mismatch_weight"] = [](PathMapWindowParams& p, const std::string& v) {
      p.measurement.dimension_mismatch_weight = ParseNumber("dimension_mismatch_weight", v);
    };
    t["width_tolerance_m"] = [](PathMapWindowParams& p, const std::string& v) {
      p.measurement.width_tolerance_m = ParseNumber("width_tolerance_m", v);
    };
    t["width_tolerance_rel"] = [](PathMapWindowParams& p, const std::string& v) {
      p.measurement.width_tolerance_rel = ParseNumber("width_tolerance_rel", v);
    };
    t["min_landmark_existence"] = [](PathMapWindowParams& p, const std::string& v) {
      p.min_landmark_existence = ParseNumber("min_landmark_existence", v);
    };
    t["node_feature_limit"] = [](PathMapWindowParams& p, const std::string& v) {
      if (v == "1" || v == "true" || v == "on") p.node_feature_limit = true;
      else if (v == "0" || v == "false" || v == "off") p.node_feature_limit = false;
      else throw Error("pathmap parameter node_feature_limit: '" + v + "' is not a boolean (true/false)");
    };
    t["search_radius_m"] = [](PathMapWindowParams& p, const std::string& v) {
      p.index.search_radius_m = ParseNumber("search_radius_m", v);
    };
    t["heading_weight_m_per_deg"] = [](PathMapWindowParams& p, const std::string& v) {
      p.index.heading_weight_m_per_deg = ParseNumber("heading_weight_m_per_deg", v);
    };
    return t;
  }();
  return table;
}

}  // namespace

bool PathMapWindowParams::Validate(std::string* error) const {
  if (!road.Validate(error) || !measurement.Validate(error) || !index.Validate(error)) return false;
  if (!(min_landmark_existence >= 0.0 && min_landmark_existence <= 1.0)) {
    if (error) *error = "pathmap min_landmark_existence must be in [0, 1]";
    return false;
  }
  return true;
}

void PathMapWindowParams::Apply(const std::map<std::string, std::string>& overrides) {
  const std::vector<std::string> road_names = mcl::RoadMclParamNames();
  const auto& t = LandmarkSetters();
  std::map<std::string, std::string> road_overrides;
  for (const auto& [name, value] : overrides) {
    if (std::find(road_names.begin(), road_names.end(), name) != road_names.end()) {
      road_overrides[name] = value;
      continue;
    }
    const auto it = t.find(name);
    if (it == t.end()) {
      std::vector<std::string> all = road_names;
      for (const auto& kv : t) all.push_back(kv.first);
      throw Error("pathmap (engine window): unknown parameter '" + name + "' (closest valid name: '" +
                  ClosestName(name, all) + "')");
    }
    it->second(*this, value);
  }
  // All of paper A's overrides at once: ApplyOverrides validates the combination (e.g. ugd_low
  // below ugd_high), which one key at a time could not.
  if (!road_overrides.empty()) mcl::ApplyOverrides(road_overrides, &road);
}

void PathMapWindowParams::Set(const std::string& name, const std::string& value) { Apply({{name, value}}); }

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
