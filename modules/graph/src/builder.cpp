#include "maploc/graph/builder.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "maploc/common/error.hpp"
#include "maploc/graph/edges.hpp"

namespace maploc::graph {
namespace {

// Landmark variables live far above the keyframe ids (keyframe k has id k).
constexpr int64_t kLandmarkIdBase = int64_t{1} << 40;

bool Finite(const SE2& T) { return std::isfinite(T.x) && std::isfinite(T.y) && std::isfinite(T.theta); }

bool IsPd(const Eigen::Matrix3d& m, int n) { return ValidateInformation(m, n, nullptr); }

Eigen::Matrix3d Embed(const Eigen::Matrix2d& m) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Zero();
  r.topLeftCorner<2, 2>() = m;
  return r;
}

}  // namespace

double OuIntegratedVariance(double sigma, double corr, double span) {
  if (!(sigma > 0) || !(corr > 0) || !(span > 0)) return 0.0;
  const double r = span / corr;
  // r - 1 + exp(-r) loses all digits for small r: its series r^2/2 - r^3/6 + r^4/24 there.
  const double f = r < 1e-3 ? r * r * (0.5 - r / 6.0 + r * r / 24.0) : r - 1.0 + std::exp(-r);
  return 2.0 * sigma * sigma * corr * corr * f;
}

Eigen::Matrix3d OdometryBiasCovariance(const SE2& step, const BuilderParams& p) {
  Eigen::Matrix3d Q = Eigen::Matrix3d::Zero();
  const Eigen::Vector2d d = step.translation();
  const double l = d.norm();
  if (!(l > 0)) return Q;
  auto per_metre = [&](double sigma, double corr) {
    const double span = p.odom_bias_match_m > 0 ? p.odom_bias_match_m : corr;
    return OuIntegratedVariance(sigma, corr, span) / span;
  };
  // Scale error e_s: the increment is (1 + e_s) d, so the error e_s d lies along d.
  Q.topLeftCorner<2, 2>() = per_metre(p.odom_scale_bias_std, p.odom_scale_bias_corr_m) / l * d * d.transpose();
  // Heading-rate bias w [rad/m]: dtheta error w l.
  Q(2, 2) = per_metre(p.odom_heading_bias_std_rad_per_m, p.odom_heading_bias_corr_m) * l;
  return Q;
}

double CorrelatedPriorInflation(double dt_s, double tau_s) {
  if (!(tau_s > 0)) return 1.0;
  if (!(dt_s > 0)) dt_s = 1e-3;  // same-time estimates: as good as fully correlated
  const double rho = std::exp(-dt_s / tau_s);
  return (1.0 + rho) / (1.0 - rho);
}

bool BuilderParams::Validate(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  const std::string range = params::Check(*this);
  if (!range.empty()) return fail(range);
  std::string solver_why;
  if (!solver.Validate(&solver_why)) return fail("solver." + solver_why);
  // Optimize() runs between messages at 1-2 Hz: it needs a budget, not "unlimited".
  if (!(solver.max_solve_ms > 0)) return fail("solver.max_solve_ms must be > 0: the builder solves in a time budget [ms]");
  return true;
}

std::vector<MapFeature> PointFeatureMap::Near(const Eigen::Vector2d& p, double radius) const {
  // The gate includes its boundary (distance <= radius) and the kd-tree's radius search does
  // not: search a hair wider, keep the squared distances within radius^2.
  std::vector<MapFeature> out;
  for (const FeatureNeighbour& n : index_.WithinRadius(p, radius * (1.0 + 1e-9) + 1e-12)) {
    const MapFeature& f = index_.features()[n.index];
    if ((f.p_map - p).squaredNorm() <= radius * radius) out.push_back(f);
  }
  return out;
}

GraphBuilder::GraphBuilder(const BuilderParams& params, std::shared_ptr<const FeatureMap> features)
    : params_(params), features_(std::move(features)) {
  std::string why;
  if (!params_.Validate(&why)) throw Error("graph builder params: " + why);
  solver_.set_options(params_.solver);
}

bool GraphBuilder::OdomAt(int64_t utime, SE2* T) const {
  const int64_t tol = static_cast<int64_t>(params_.max_time_offset_s * 1e6);
  int64_t best = tol + 1;
  for (auto it = odom_history_.rbegin(); it != odom_history_.rend(); ++it) {
    const int64_t d = std::llabs(it->first - utime);
    if (d < best) {
      best = d;
      *T = it->second;
    }
    if (it->first < utime - tol) break;
  }
  return best <= tol;
}

void GraphBuilder::AddOdometry(const OdometryIncrement& in) {
  ++counters_.odometry;
  bool lost = in.lost();
  const SE2 T_prev_cur = in.T_prev_cur();
  if (!Finite(in.T_odom_body) || !Finite(T_prev_cur)) {
    ++counters_.bad_input;
    return;  // nothing usable: the next integrated pose bridges the gap
  }
  Eigen::Matrix3d Q = in.cov;
  if (!Q.allFinite() || !IsPd(Q + Eigen::Matrix3d::Identity() * 1e-12, 3)) {
    if (!lost) ++counters_.bad_input;
    lost = true;
  }
  if (lost) {
    ++counters_.lost_odometry;
    Q = Eigen::Vector3d(std::pow(params_.lost_odom_sigma_xy_m, 2), std::pow(params_.lost_odom_sigma_xy_m, 2),
                        std::pow(params_.lost_odom_sigma_theta_rad, 2))
            .asDiagonal();
  }
  Q.diagonal() += Eigen::Vector3d(std::pow(params_.min_odom_sigma_xy_m, 2), std::pow(params_.min_odom_sigma_xy_m, 2),
                                  std::pow(params_.min_odom_sigma_theta_rad, 2));
  if (!lost) Q += OdometryBiasCovariance(T_prev_cur, params_);
  odom_history_.emplace_back(in.utime, in.T_odom_body);
  while (static_cast<int>(odom_history_.size()) > params_.odom_history) odom_history_.pop_front();
  last_utime_ = in.utime;
  last_T_odom_body_ = in.T_odom_body;
  if (!started_) {
    if (params_.start_without_global_pose) {
      // Dead reckoning until the first global pose: map frame = odometry frame for now.
      Keyframe kf;
      kf.utime = in.utime;
      kf.pose_id = next_pose_id_++;
      kf.T_odom_body = in.T_odom_body;
      graph_.AddPose(kf.pose_id, in.T_odom_body);
      keyframes_.push_back(kf);
      ++counters_.keyframes;
      started_ = true;
      T_kf_cur_ = SE2();
      cov_kf_cur_.setZero();
    }
    return;
  }

  // Mean from the integrated pose (robust to a lost message), covariance by first-order
  // propagation of T_kf_cur (+) d: Sigma' = F Sigma F^T + G Q G^T.
  Eigen::Matrix3d F, G;
  ComposeJacobians(T_kf_cur_, T_prev_cur, &F, &G);
  cov_kf_cur_ = F * cov_kf_cur_ * F.transpose() + G * Q * G.transpose();
  T_kf_cur_ = Between(keyframes_.back().T_odom_body, in.T_odom_body);
  if (std::hypot(T_kf_cur_.x, T_kf_cur_.y) >= params_.keyframe_distance_m ||
      std::abs(T_kf_cur_.theta) >= params_.keyframe_angle_rad) {
    AddKeyframe(in);
  }
}

void GraphBuilder::AddKeyframe(const OdometryIncrement& in) {
  const Keyframe& prev = keyframes_.back();
  Keyframe kf;
  kf.utime = in.utime;
  kf.pose_id = next_pose_id_++;
  kf.T_odom_body = in.T_odom_body;
  const SE2 T_map_prev = graph_.variables()[graph_.VariableIndex(prev.pose_id)].pose();
  graph_.AddPose(kf.pose_id, T_map_prev * T_kf_cur_);
  // The edge error lives in the frame of z (algorithms.md §5.1 item 1): cov(e) = M Sigma M^T
  // with M = diag(R_z^T, 1).
  Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
  M.topLeftCorner<2, 2>() = T_kf_cur_.rotation().transpose();
  Eigen::Matrix3d cov_e = M * cov_kf_cur_ * M.transpose();
  cov_e = 0.5 * (cov_e + cov_e.transpose());
  graph_.AddOdometryEdge(prev.pose_id, kf.pose_id, T_kf_cur_, cov_e.inverse());
  keyframes_.push_back(kf);
  ++counters_.keyframes;
  T_kf_cur_ = SE2();
  cov_kf_cur_.setZero();
  AddLandmarkEdges(keyframes_.back());
  if (params_.window_keyframes > 0) {
    const int limit = static_cast<int>(keyframes_.size()) - params_.window_keyframes;
    if (fixed_until_ < limit) {
      for (; fixed_until_ < limit; ++fixed_until_) graph_.SetFixed(keyframes_[fixed_until_].pose_id, true);
      for (auto& [tid, st] : landmark_of_track_) {
        const int v = graph_.VariableIndex(st.var_id);
        if (!graph_.variables()[v].fixed && st.last_keyframe < fixed_until_) {
          graph_.SetFixed(st.var_id, true);
          st.window_fixed = true;
        }
      }
    }
  }
}

void GraphBuilder::AddGlobalPose(const GlobalPoseInput& in) {
  if (!in.valid) {
    ++counters_.priors_invalid;
    return;
  }
  if (!Finite(in.T_map_body) || !in.cov.allFinite() || !IsPd(in.cov, 3)) {
    ++counters_.bad_input;
    return;
  }
  SE2 T_odom_mcl;
  if (!OdomAt(in.utime, &T_odom_mcl)) {
    ++counters_.priors_unmatched_time;
    return;
  }
  // cov: one estimate's uncertainty (gates it); cov_prior adds its correlation with the
  // previous prior (the information it carries).
  const Eigen::Matrix3d cov = params_.prior_cov_inflation * in.cov;
  const RobustKernel kernel = RobustKernel::Dcs(params_.prior_dcs_phi);
  if (!started_) {
    StartAtGlobalPose(in, T_odom_mcl, cov, kernel);
    return;
  }
  Keyframe& kf = keyframes_.back();
  const bool replaces = kf.prior_edge >= 0;
  const int64_t prev_utime = replaces ? kf.prev_prior_utime : last_prior_utime_;
  const double dt_s = prev_utime >= 0 ? (in.utime - prev_utime) * 1e-6 : HUGE_VAL;
  if (!replaces && params_.prior_interval_s > 0 && dt_s < params_.prior_interval_s) {
    ++counters_.priors_subsampled;
    return;
  }
  const Eigen::Matrix3d cov_prior = CorrelatedPriorInflation(dt_s, params_.prior_correlation_s) * cov;
  const SE2 z = in.T_map_body * Between(T_odom_mcl, kf.T_odom_body);
  if (!aligned_) {
    // First global pose: move the dead-reckoning graph rigidly so the newest keyframe sits on it.
    const SE2 T_map_odom = z * graph_.variables()[graph_.VariableIndex(kf.pose_id)].pose().Inverse();
    for (Variable& v : graph_.mutable_variables()) {
      if (v.type == VariableType::kPose) {
        v.value = (T_map_odom * v.pose()).vector();
      } else {
        v.value.head<2>() = T_map_odom * Eigen::Vector2d(v.value.head<2>());
      }
    }
    aligned_ = true;
    kf.prior_edge = graph_.AddPosePrior(kf.pose_id, z, cov_prior.inverse(), kernel);
    kf.prev_prior_utime = prev_utime;
    last_prior_utime_ = in.utime;
    ++counters_.priors_added;
    return;
  }
  const SE2 x = graph_.variables()[graph_.VariableIndex(kf.pose_id)].pose();
  const Eigen::Vector3d e = PosePriorError(x, z, nullptr);
  // Gate against the estimate: the MCL may jump to a wrong mode (algorithms.md §5.1 item 4).
  const Eigen::Matrix3d S = cov + smoothed_.cov;
  const double d2 = e.dot(S.inverse() * e);
  if (d2 > params_.prior_gate_chi2) {
    if (consecutive_gated_ < params_.prior_max_consecutive_gated) {
      ++counters_.priors_gated;
      ++consecutive_gated_;
      return;
    }
    const int newest = static_cast<int>(keyframes_.size()) - 1;
    if (params_.reset_anchor_keyframes > 0 && last_anchor_keyframe_ >= 0 &&
        newest - last_anchor_keyframe_ <= params_.reset_anchor_keyframes) {
      ++counters_.priors_gated;
      ++counters_.resets_refused;
      return;
    }
    // The filter has disagreed for long: it relocalised (kidnapping, re-initialisation). Its
    // history in the graph is wrong in the new frame, so the graph restarts on the new estimate.
    ++counters_.resets;
    consecutive_gated_ = 0;
    ResetGraph();
    StartAtGlobalPose(in, T_odom_mcl, cov, kernel);
    return;
  }
  consecutive_gated_ = 0;
  if (replaces) {
    graph_.UpdateEdge(kf.prior_edge, z.vector(), cov_prior.inverse(), kernel);  // the newest estimate wins
  } else {
    kf.prior_edge = graph_.AddPosePrior(kf.pose_id, z, cov_prior.inverse(), kernel);
    kf.prev_prior_utime = prev_utime;
  }
  last_prior_utime_ = in.utime;
  ++counters_.priors_added;
}

void GraphBuilder::StartAtGlobalPose(const GlobalPoseInput& in, const SE2& T_odom_mcl, const Eigen::Matrix3d& cov,
                                     const RobustKernel& kernel) {
  // The graph starts at the newest VO frame, placed by the global pose.
  Keyframe kf;
  kf.utime = last_utime_;
  kf.pose_id = next_pose_id_++;
  kf.T_odom_body = last_T_odom_body_;
  const SE2 T_map_kf = in.T_map_body * Between(T_odom_mcl, last_T_odom_body_);
  graph_.AddPose(kf.pose_id, T_map_kf);
  kf.prior_edge = graph_.AddPosePrior(kf.pose_id, T_map_kf, cov.inverse(), kernel);
  last_prior_utime_ = in.utime;
  keyframes_.push_back(kf);
  ++counters_.keyframes;
  ++counters_.priors_added;
  started_ = true;
  aligned_ = true;
  T_kf_cur_ = SE2();
  cov_kf_cur_.setZero();
}

void GraphBuilder::ResetGraph() {
  graph_.Clear();
  keyframes_.clear();
  landmark_of_track_.clear();
  pending_tracks_.clear();
  landmarks_out_.clear();
  smoothed_ = SmoothedPose();
  fixed_until_ = 0;
  last_prior_utime_ = -1;
  last_anchor_keyframe_ = -1;
  started_ = aligned_ = false;
}

void GraphBuilder::AddTracks(const TracksInput& in) {
  ++counters_.tracks_msgs;
  for (const TrackObservation& t : in.tracks) {
    if (!t.observed) continue;
    if (!t.p_odom.allFinite() || !t.cov.allFinite()) {
      ++counters_.bad_input;
      continue;
    }
    pending_tracks_[t.track_id] = PendingTrack{t, in.utime};
  }
}

void GraphBuilder::AddLandmarkEdges(const Keyframe& kf) {
  const SE2 T_kf_odom = kf.T_odom_body.Inverse();
  const Eigen::Matrix2d R = T_kf_odom.rotation();
  const SE2 T_map_kf = graph_.variables()[graph_.VariableIndex(kf.pose_id)].pose();
  for (const auto& [track_id, p] : pending_tracks_) {
    // The track is estimated in the odometry frame: express it in this keyframe (eq. 10).
    const Eigen::Vector2d z = T_kf_odom * p.obs.p_odom;
    Eigen::Matrix2d cov = R * p.obs.cov * R.transpose();
    cov = 0.5 * (cov + cov.transpose());
    cov.diagonal().array() += params_.landmark_min_sigma_m * params_.landmark_min_sigma_m;
    if (!IsPd(Embed(cov), 2)) {
      ++counters_.bad_input;
      continue;
    }
    auto it = landmark_of_track_.find(track_id);
    if (it == landmark_of_track_.end()) {
      LandmarkState st;
      st.var_id = kLandmarkIdBase + next_landmark_id_++;
      st.class_id = p.obs.class_id;
      graph_.AddPoint(st.var_id, T_map_kf * z);
      it = landmark_of_track_.emplace(track_id, st).first;
      ++counters_.landmarks;
    }
    graph_.AddPoseLandmarkEdge(kf.pose_id, it->second.var_id, z, cov.inverse(),
                               RobustKernel::Cauchy(params_.landmark_cauchy_delta));
    ++it->second.observations;
    it->second.last_keyframe = static_cast<int>(keyframes_.size()) - 1;
    if (it->second.feature_id >= 0) last_anchor_keyframe_ = it->second.last_keyframe;
    ++counters_.landmark_edges;
  }
  pending_tracks_.clear();
}

bool GraphBuilder::RecentLandmark(const LandmarkState& st, int newest) const {
  return params_.feature_reuse_keyframes <= 0 || newest - st.last_keyframe <= params_.feature_reuse_keyframes;
}

bool GraphBuilder::BestFeatureInGate(const Eigen::Vector2d& l, const Eigen::Matrix2d& cov,
                                     const std::vector<int32_t>& used, const std::vector<int32_t>& used_before,
                                     FeatureCandidate* best) const {
  const double sa2 = params_.feature_assoc_sigma_m * params_.feature_assoc_sigma_m;
  int in_gate = 0;
  for (const MapFeature& f : features_->Near(l, params_.feature_search_radius_m)) {
    if (std::find(used.begin(), used.end(), f.id) != used.end()) continue;
    // A feature an earlier pass matched: the graph already holds where it is (the old node is
    // on it), so the revisiting landmark must agree with it without the Sigma_assoc allowance.
    const bool revisit = std::find(used_before.begin(), used_before.end(), f.id) != used_before.end();
    const Eigen::Matrix2d S = f.cov_m2 + (revisit ? 0.0 : sa2) * Eigen::Matrix2d::Identity() + cov;
    const Eigen::Vector2d r = l - f.p_map;
    const double d2 = r.dot(S.inverse() * r);
    if (!(d2 <= params_.feature_gate_chi2)) continue;
    if (in_gate++ == 0 || d2 < best->d2) *best = FeatureCandidate{d2, best->track_id, f};
  }
  // Two features inside the gate: ambiguous, wait until the landmark is better known.
  return in_gate == 1;
}

bool GraphBuilder::FeatureCrowded(int32_t track_id, const MapFeature& f, const Eigen::Matrix2d& cov,
                                  int newest) const {
  const double sa2 = params_.feature_assoc_sigma_m * params_.feature_assoc_sigma_m;
  const Eigen::Matrix2d S = f.cov_m2 + sa2 * Eigen::Matrix2d::Identity() + cov;
  const Eigen::Matrix2d S_inv = S.inverse();
  for (const auto& [tid2, st2] : landmark_of_track_) {
    if (tid2 == track_id || !RecentLandmark(st2, newest)) continue;
    const Eigen::Vector2d r = graph_.variables()[graph_.VariableIndex(st2.var_id)].point() - f.p_map;
    if (r.dot(S_inv * r) <= params_.feature_gate_chi2) return true;
  }
  return false;
}

void GraphBuilder::AnchorOnFeature(LandmarkState* st, const MapFeature& f) {
  const double sa2 = params_.feature_assoc_sigma_m * params_.feature_assoc_sigma_m;
  st->feature_id = static_cast<int32_t>(f.id);
  const Eigen::Matrix2d Sf = f.cov_m2 + sa2 * Eigen::Matrix2d::Identity();
  if (f.cov_known && params_.fix_landmarks_with_known_feature) {
    graph_.mutable_variables()[graph_.VariableIndex(st->var_id)].value.head<2>() = f.p_map;
    graph_.SetFixed(st->var_id, true);
    st->cov = f.cov_m2;  // the node is now the surveyed feature
    ++counters_.landmarks_fixed;
  } else if (IsPd(Embed(Sf), 2)) {
    st->feature_edge = graph_.AddPointPrior(st->var_id, f.p_map, Sf.inverse(), RobustKernel::Dcs(params_.feature_dcs_phi));
    ++counters_.feature_constraints;
  }
}

void GraphBuilder::AssociateFeatures() {
  if (!features_ || !aligned_) return;  // map features live in the map frame
  const int newest = static_cast<int>(keyframes_.size()) - 1;
  // Landmarks of a previous pass (not seen for feature_reuse_keyframes) neither hold their
  // feature nor crowd a gate: the same object may come back under a new track id.
  std::vector<int32_t> used, used_before;  // by a recent landmark / only by earlier passes
  for (const auto& [tid, st] : landmark_of_track_) {
    if (st.feature_id >= 0) (RecentLandmark(st, newest) ? used : used_before).push_back(st.feature_id);
  }
  std::map<int32_t, Eigen::Matrix2d> cov_of_track;
  for (const auto& l : landmarks_out_) cov_of_track[l.track_id] = l.cov;
  std::vector<FeatureCandidate> candidates;
  for (auto& [tid, st] : landmark_of_track_) {
    if (st.feature_id >= 0 || st.observations < params_.feature_min_observations) continue;
    const auto c = cov_of_track.find(tid);
    // Only landmarks with a marginal covariance: a guessed one makes the gate meaningless.
    if (c == cov_of_track.end() || !c->second.allFinite() || !(c->second.trace() > 0)) continue;
    const Eigen::Vector2d l = graph_.variables()[graph_.VariableIndex(st.var_id)].point();
    FeatureCandidate best{0, tid, {}};
    if (!BestFeatureInGate(l, c->second, used, used_before, &best)) continue;
    // Another landmark inside the same feature's gate: ambiguous the other way round (a
    // landmark missing from the map next to one that is in it).
    if (!FeatureCrowded(tid, best.feature, c->second, newest)) candidates.push_back(best);
  }
  // Greedy one-to-one assignment in ascending Mahalanobis distance (paper B, algorithms.md §4).
  std::sort(candidates.begin(), candidates.end(),
            [](const FeatureCandidate& a, const FeatureCandidate& b) { return a.d2 < b.d2; });
  for (const FeatureCandidate& cand : candidates) {
    if (std::find(used.begin(), used.end(), cand.feature.id) != used.end()) continue;
    used.push_back(static_cast<int32_t>(cand.feature.id));
    AnchorOnFeature(&landmark_of_track_[cand.track_id], cand.feature);
  }
}

Summary GraphBuilder::Optimize() {
  if (!started_) {
    Summary s;
    s.termination = Termination::kNoVariables;
    s.message = "no keyframe yet";
    return s;
  }
  const Summary s = solver_.Solve(graph_);
  ++counters_.optimizations;
  if (s.termination == Termination::kFailed) ++counters_.solver_failures;
  if (s.termination == Termination::kTimeBudget) ++counters_.time_budget_hits;
  AssociateFeatures();
  UpdateOutputs();
  return s;
}

void GraphBuilder::UpdateOutputs() {
  const int newest = graph_.VariableIndex(keyframes_.back().pose_id);
  std::vector<int> request = {newest};
  std::vector<LandmarkState*> free_landmarks;
  for (auto& entry : landmark_of_track_) {
    const int v = graph_.VariableIndex(entry.second.var_id);
    if (graph_.variables()[v].fixed) continue;  // keeps its last marginal
    request.push_back(v);
    free_landmarks.push_back(&entry.second);
  }
  std::vector<Eigen::MatrixXd> cov;
  const bool have_cov = params_.compute_covariances && solver_.ComputeMarginals(graph_, request, &cov);
  if (params_.compute_covariances && !have_cov) ++counters_.covariance_failures;
  smoothed_.cov = have_cov ? Eigen::Matrix3d(cov[0]) : Eigen::Matrix3d::Zero();
  if (have_cov) {
    for (size_t k = 0; k < free_landmarks.size(); ++k) free_landmarks[k]->cov = cov[k + 1];
  }
  landmarks_out_.clear();
  for (const auto& [tid, st] : landmark_of_track_) {
    LandmarkEstimate e;
    e.track_id = tid;
    e.feature_id = st.feature_id;
    e.class_id = st.class_id;
    const Variable& v = graph_.variables()[graph_.VariableIndex(st.var_id)];
    e.p_map = v.point();
    e.fixed = v.fixed && !st.window_fixed;  // fixed on a map feature (not just left the window)
    e.cov = st.cov;
    landmarks_out_.push_back(e);
  }
}

SmoothedPose GraphBuilder::Smoothed() const {
  SmoothedPose out;
  if (!started_) return out;
  const Keyframe& kf = keyframes_.back();
  const SE2 T_map_kf = graph_.variables()[graph_.VariableIndex(kf.pose_id)].pose();
  out.utime = last_utime_;
  out.T_map_body = T_map_kf * T_kf_cur_;
  // Newest keyframe's marginal carried to now: F P F^T + R Sigma_kf_cur R^T.
  Eigen::Matrix3d F, G;
  ComposeJacobians(T_map_kf, T_kf_cur_, &F, &G);
  out.cov = F * smoothed_.cov * F.transpose() + G * cov_kf_cur_ * G.transpose();
  out.valid = aligned_;
  return out;
}

}  // namespace maploc::graph
