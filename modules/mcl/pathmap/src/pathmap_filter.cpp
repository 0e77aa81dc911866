#include "maploc/mcl/pathmap/pathmap_filter.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "maploc/common/error.hpp"

namespace maploc::pathmap {
namespace {

bool Fail(std::string* error, const std::string& msg) {
  if (error) *error = msg;
  return false;
}

}  // namespace

bool PathMapFilterParams::Validate(std::string* error) const {
  if (!mcl.Validate(error) || !index.Validate(error)) return false;
  const std::string e = params::Check(*this);
  if (!e.empty()) return Fail(error, "pathmap " + e);
  if (index.search_radius_m < mcl.measurement.distance_truncation_m)
    return Fail(error, "pathmap search_radius_m must be >= distance_truncation_m (else distances in between jump to the truncation)");
  return true;
}

PathMapFilter::PathMapFilter(const PathMapFilterParams& params, std::shared_ptr<const PathMapIndex> map)
    : params_(params), map_(map), mcl_(params.mcl, map) {
  std::string err;
  if (!params_.Validate(&err)) throw Error(err);
  landmarks_.reserve(256);
}

void PathMapFilter::Reset() {
  mcl_.Reset();
  disagree_count_ = 0;
}

void PathMapFilter::InitFromPlace(const mcl::PlaceMatch& place) {
  GnssPrior g;
  g.x = place.x;
  g.y = place.y;
  g.cov = Eigen::Matrix2d::Identity() * params_.place_init_sigma_m * params_.place_init_sigma_m;
  // The database heading is the recorded driving direction; the path direction is used when
  // unknown (the Path-Map is oriented along the route).
  g.has_heading = place.heading_known && std::isfinite(place.heading_rad);
  g.heading_rad = place.heading_rad;
  g.heading_std_rad = params_.mcl.init_heading_std_deg * M_PI / 180.0;
  if (mcl_.InitFromGnss(g)) ++counters_.inits;
}

void PathMapFilter::UseFix(const mcl::PositionFix& fix) {
  const bool ok = std::isfinite(fix.x) && std::isfinite(fix.y) && fix.cov.allFinite();
  if (!ok) {
    ++counters_.out_of_map;
    return;
  }
  if (mcl_.state() != FilterState::kNotInitialized || !params_.init_from_fix) return;
  GnssPrior g;
  g.x = fix.x;
  g.y = fix.y;
  g.cov = fix.cov;
  if (mcl_.InitFromGnss(g)) {
    ++counters_.inits;
    ++counters_.fix_used;
  }
}

// A known start pose: paper B's Gaussian initialisation with the pose's heading.
void PathMapFilter::UsePosePrior(const mcl::PosePrior& pose) {
  if (mcl_.state() != FilterState::kNotInitialized) return;
  GnssPrior g;
  g.x = pose.x;
  g.y = pose.y;
  const double s = std::max(pose.sigma_m, 1e-3);  // a positive-definite covariance for the exact pose
  g.cov = Eigen::Matrix2d::Identity() * s * s;
  g.has_heading = true;
  g.heading_rad = pose.heading_rad;
  g.heading_std_rad = pose.heading_sigma_rad;
  if (mcl_.InitFromGnss(g)) {
    ++counters_.inits;
    ++counters_.fix_used;
  }
}

// Paper A's mutual check (not in paper B), so both modes use the place matches alike.
void PathMapFilter::MutualCheck(const mcl::PlaceMatch& place) {
  const SE2& e = mcl_.estimate().T_map_body;
  if (std::hypot(e.x - place.x, e.y - place.y) <= params_.mutual_check_eps_m) {
    disagree_count_ = 0;
    return;
  }
  // The disagreeing matches must also agree with each other (an aliased match lands at a random
  // wrong place; n_c of them in a row would otherwise re-initialize wrongly).
  const bool consistent =
      disagree_count_ > 0 && std::hypot(place.x - disagree_x_, place.y - disagree_y_) <= params_.mutual_check_eps_m;
  disagree_count_ = consistent ? disagree_count_ + 1 : 1;
  disagree_x_ = place.x;
  disagree_y_ = place.y;
  if (disagree_count_ >= params_.mutual_check_count) {
    InitFromPlace(place);
    ++counters_.reinits;
    reinit_this_step_ = true;
    disagree_count_ = 0;
  }
}

void PathMapFilter::UsePlace(const mcl::PlaceMatch& place) {
  const bool place_ok = place.confident && place.node_id >= 0 && std::isfinite(place.x) && std::isfinite(place.y);
  if (!place_ok) {
    ++counters_.place_rejected;
    return;
  }
  ++counters_.place_used;
  on_road_ = place.on_road;
  const bool init_now = mcl_.state() == FilterState::kNotInitialized && params_.init_from_place;
  if (init_now) {
    InitFromPlace(place);
  } else if (params_.mutual_check && mcl_.estimate().valid) {
    MutualCheck(place);
  }
  if (params_.place_updates && !init_now && !reinit_this_step_ && mcl_.state() == FilterState::kOk && mcl_.estimate().valid)
    mcl_.ApplyPositionLikelihood(place.x, place.y, params_.place_sigma_m);
}

// The odometry step of a VO increment: mono increments scaled by the VO's ground-plane scale
// (paper B has no scale estimation). A frame without usable VO is a zero step, so that its
// landmarks are still weighed.
OdometryStep PathMapFilter::StepFromVo(const mcl::FilterInput& in) {
  OdometryStep u;
  u.delta = SE2(0.0, 0.0, 0.0);
  if (!in.has_vo) return u;
  const OdometryIncrement& v = in.vo;
  const double scale = v.kind == OdometryKind::kMono ? (v.ground_scale > 0.0 ? v.ground_scale : params_.mono_default_scale) : 1.0;
  if (v.status == OdometryStatus::kLost) {
    ++counters_.vo_lost;
    return u;
  }
  if (!std::isfinite(v.dx) || !std::isfinite(v.dy) || !std::isfinite(v.dheading) ||
      std::hypot(v.dx, v.dy) * scale > params_.max_vo_step_m || std::abs(v.dheading) > M_PI) {
    ++counters_.vo_rejected;
    return u;
  }
  u.delta = SE2(v.dx * scale, v.dy * scale, v.dheading);
  u.cov = v.cov;
  u.cov.topLeftCorner<2, 2>() *= scale * scale;
  u.cov.block<2, 1>(0, 2) *= scale;
  u.cov.block<1, 2>(2, 0) *= scale;
  ++counters_.vo_used;
  return u;
}

mcl::FilterOutput PathMapFilter::Output(const mcl::FilterInput& in, const PathMapEstimate& est, int64_t updates_before) {
  mcl::FilterOutput out;
  out.utime = in.utime;
  const PathMapCounters& c = mcl_.counters();
  if (mcl_.state() == FilterState::kNotInitialized || !est.valid) {
    out.state = mcl::FilterState::kNotInitialized;
  } else if (reinit_this_step_) {
    out.state = mcl::FilterState::kReinit;
  } else {
    out.state = est.mode_weight >= params_.ok_mode_weight ? mcl::FilterState::kOk : mcl::FilterState::kInitializing;
  }
  if (est.valid) {
    out.x = est.T_map_body.x;
    out.y = est.T_map_body.y;
    out.heading_rad = est.T_map_body.theta;
    out.cov = est.cov;
  }
  out.scale_mean = 1.0;
  out.scale_std = 0.0;
  out.on_road = on_road_;
  out.num_particles = static_cast<int32_t>(mcl_.particles().size());
  out.ess = est.ess;
  out.mode_weight = est.mode_weight;
  out.reinit_count = static_cast<int32_t>(counters_.reinits);
  out.measurement_applied = c.updates > updates_before;
  counters_.measurement_updates = c.updates;
  counters_.resamples = c.resamples;
  counters_.out_of_map = c.out_of_map;
  counters_.extra = {{"keyframes", c.keyframes},          {"landmark_updates", c.landmark_updates},
                     {"weight_collapse", c.weight_collapse}, {"bad_covariance", c.bad_covariance},
                     {"bad_gnss", c.bad_gnss},            {"landmarks_associated", est.num_associated}};
  out.counters = counters_;
  return out;
}

mcl::FilterOutput PathMapFilter::Update(const mcl::FilterInput& in) {
  ++counters_.steps;
  reinit_this_step_ = false;
  const int64_t updates_before = mcl_.counters().updates;
  // Initialization (paper B, III-C.3): a position fix, else a confident place match, else
  // (when configured) uniform along the Path-Map.
  if (in.has_fix) UseFix(in.fix);
  if (in.has_pose_prior) UsePosePrior(in.pose_prior);
  if (in.has_place) UsePlace(in.place);
  if (mcl_.state() == FilterState::kNotInitialized && params_.init_uniform) {
    mcl_.InitUniform();
    ++counters_.inits;
  }
  // Landmarks in the vehicle frame.
  landmarks_.clear();
  if (in.has_landmarks)
    SelectLandmarks(in.landmarks, params_.min_landmark_existence, &landmarks_, &counters_.landmarks_used,
                    &counters_.landmarks_rejected);
  const OdometryStep u = StepFromVo(in);
  const PathMapEstimate& est = mcl_.Step(u, landmarks_.data(), landmarks_.size());
  return Output(in, est, updates_before);
}

void SelectLandmarks(const std::vector<mcl::LandmarkObservation>& in, double min_existence,
                     std::vector<LandmarkObs>* out, int64_t* used, int64_t* rejected) {
  out->clear();
  for (const auto& l : in) {
    if (!(l.existence >= min_existence)) continue;
    if (!std::isfinite(l.x_body) || !std::isfinite(l.y_body) || !l.cov.allFinite() || !(l.cov(0, 0) > 0.0) ||
        !(l.cov(0, 0) * l.cov(1, 1) - l.cov(0, 1) * l.cov(1, 0) > 0.0)) {
      ++*rejected;
      continue;
    }
    if (out->size() == out->capacity()) break;  // no allocation in the loop
    LandmarkObs z;
    z.x_body_m = l.x_body;
    z.y_body_m = l.y_body;
    z.cov_body = l.cov;
    z.class_id = l.class_id;
    z.width_m = l.width_m > 0.0 ? l.width_m : -1.0;
    out->push_back(z);
    ++*used;
  }
}

void PathMapFilter::GetParticles(size_t max_count, std::vector<mcl::ParticlePose>* out) const {
  out->clear();
  const auto& p = mcl_.particles();
  if (p.empty() || max_count == 0) return;
  std::vector<double> w;
  mcl_.Weights(&w);
  const size_t step = std::max<size_t>(1, (p.size() + max_count - 1) / max_count);
  for (size_t i = 0; i < p.size() && out->size() < max_count; i += step)
    out->push_back({static_cast<float>(p[i].x), static_cast<float>(p[i].y), static_cast<float>(p[i].theta), 1.f,
                    static_cast<float>(w[i])});
}

}  // namespace maploc::pathmap
