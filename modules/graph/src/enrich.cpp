#include "maploc/graph/enrich.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace maploc::graph {

const char* FeatureSourceName(FeatureSource s) {
  switch (s) {
    case FeatureSource::kMap: return "map";
    case FeatureSource::kMatched: return "map+graph";
    case FeatureSource::kNew: return "graph";
  }
  return "map";
}

std::string KindOfClass(int8_t class_id) {
  switch (class_id) {
    case 1: return "landmark=tree";
    case 2: return "landmark=pole";
    case 3: return "landmark=sign";
    case 4: return "landmark=traffic_light";
    default: return "landmark=unknown";
  }
}

void LandmarkAccumulator::Update(const std::vector<LandmarkEstimate>& landmarks) {
  for (const LandmarkEstimate& l : landmarks) by_track_[l.track_id] = l;
}

std::vector<LandmarkEstimate> LandmarkAccumulator::Landmarks() const {
  std::vector<LandmarkEstimate> out;
  out.reserve(by_track_.size());
  for (const auto& entry : by_track_) out.push_back(entry.second);
  return out;
}

namespace {

bool ValidCov(const Eigen::Matrix2d& c) {
  return c.allFinite() && c(0, 0) > 0.0 && c.determinant() > 0.0;
}

double MaxSigma(const Eigen::Matrix2d& c) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(0.5 * (c + c.transpose()), Eigen::EigenvaluesOnly);
  return std::sqrt(std::max(0.0, es.eigenvalues()(1)));
}

bool InGate(const Eigen::Vector2d& a, const Eigen::Matrix2d& ca, const Eigen::Vector2d& b, const Eigen::Matrix2d& cb,
            double chi2) {
  const Eigen::Vector2d r = a - b;
  return r.dot((ca + cb).inverse() * r) <= chi2;
}

}  // namespace

std::vector<EnrichedFeature> EnrichMap(const std::vector<MapFeature>& given,
                                       const std::vector<LandmarkEstimate>& landmarks, const EnrichParams& params,
                                       EnrichSummary* summary) {
  EnrichSummary s;
  s.given = static_cast<int>(given.size());
  const Eigen::Matrix2d floor = params.min_sigma_m * params.min_sigma_m * Eigen::Matrix2d::Identity();
  std::vector<EnrichedFeature> out;
  out.reserve(given.size() + landmarks.size());
  int64_t next_id = 1;
  std::map<int64_t, size_t> index_of_id;
  for (const MapFeature& f : given) {
    index_of_id[static_cast<int32_t>(f.id)] = out.size();  // the graph's feature ids are 32-bit
    out.push_back(EnrichedFeature{f, FeatureSource::kMap, -1});
    next_id = std::max(next_id, f.id + 1);
  }
  // Matched: of several landmarks on one feature (revisits), the best known one.
  std::vector<const LandmarkEstimate*> fresh;
  for (const LandmarkEstimate& l : landmarks) {
    if (!l.p_map.allFinite() || !ValidCov(l.cov)) {
      ++s.dropped_invalid;
      continue;
    }
    const auto it = l.feature_id >= 0 ? index_of_id.find(l.feature_id) : index_of_id.end();
    if (it == index_of_id.end()) {
      fresh.push_back(&l);
      continue;
    }
    EnrichedFeature& e = out[it->second];
    const Eigen::Matrix2d cov = l.cov + floor;
    if (e.source == FeatureSource::kMatched && e.feature.cov_m2.trace() <= cov.trace()) continue;
    e.feature.p_map = l.p_map;
    e.feature.cov_m2 = cov;
    e.source = FeatureSource::kMatched;
    e.track_id = l.track_id;
  }
  for (const EnrichedFeature& e : out) s.matched += e.source == FeatureSource::kMatched;
  // New: best known first, so a duplicate (the same object under a later track id) loses.
  std::sort(fresh.begin(), fresh.end(), [](const LandmarkEstimate* a, const LandmarkEstimate* b) {
    return a->cov.trace() != b->cov.trace() ? a->cov.trace() < b->cov.trace() : a->track_id < b->track_id;
  });
  for (const LandmarkEstimate* l : fresh) {
    if (MaxSigma(l->cov) > params.max_new_sigma_m) {
      ++s.dropped_wide;
      continue;
    }
    const Eigen::Matrix2d cov = l->cov + floor;
    // Every feature so far: an unmatched given one (the association was ambiguous, the object
    // is not new), a matched one or an earlier new one (a later pass's track of the same object).
    bool duplicate = false;
    for (size_t i = 0; i < out.size() && !duplicate; ++i)
      duplicate = InGate(l->p_map, cov, out[i].feature.p_map, out[i].feature.cov_m2, params.duplicate_gate_chi2);
    if (duplicate) {
      ++s.dropped_duplicate;
      continue;
    }
    EnrichedFeature e;
    e.feature.id = next_id++;
    e.feature.kind = KindOfClass(l->class_id);
    e.feature.class_id = l->class_id;
    e.feature.p_map = l->p_map;
    e.feature.cov_m2 = cov;
    e.feature.width_m = -1.0;
    e.feature.cov_known = false;  // self-registered, not surveyed (paper B keeps the two apart)
    e.source = FeatureSource::kNew;
    e.track_id = l->track_id;
    out.push_back(e);
    ++s.added;
  }
  if (summary) *summary = s;
  return out;
}

}  // namespace maploc::graph
