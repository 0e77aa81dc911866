#include "maploc/landmarks/tracker.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "maploc/common/error.hpp"
#include "maploc/landmarks/assignment.hpp"
#include "maploc/landmarks/motion.hpp"

namespace maploc::landmarks {
namespace {

bool Finite(double v) { return std::isfinite(v); }

// Existence is kept strictly inside (0, 1): at exactly 1 the odds are infinite and a run of
// misses could never lower it again (with zero clutter a hit drives r to 1 in floating point).
constexpr double kMinExistence = 1e-12;
constexpr double kMaxExistence = 1.0 - 1e-6;
double ClampExistence(double r) { return std::min(kMaxExistence, std::max(kMinExistence, r)); }

bool FiniteMatrix(const Eigen::Matrix3d& m) { return m.allFinite(); }

/// Symmetrises and floors the eigenvalues at sigma_min² (keeps S invertible and the Joseph
/// update well conditioned). Returns false when the matrix is not positive definite.
bool ConditionCovariance(const Eigen::Matrix2d& in, double sigma_min, Eigen::Matrix2d* out) {
  const Eigen::Matrix2d sym = 0.5 * (in + in.transpose());
  if (!(sym(0, 0) > 0.0) || !(sym(1, 1) > 0.0) || !(sym.determinant() > 0.0)) return false;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es;
  es.computeDirect(sym);
  Eigen::Vector2d ev = es.eigenvalues().cwiseMax(sigma_min * sigma_min);
  *out = es.eigenvectors() * ev.asDiagonal() * es.eigenvectors().transpose();
  return true;
}

/// d² = y^T S^-1 y and det S of a 2x2 innovation covariance (closed form).
double Mahalanobis2(const Eigen::Vector2d& y, const Eigen::Matrix2d& S, double* det_out) {
  const double det = S(0, 0) * S(1, 1) - S(0, 1) * S(1, 0);
  *det_out = det;
  if (!(det > 0.0)) return kForbiddenCost;
  return (S(1, 1) * y.x() * y.x() - (S(0, 1) + S(1, 0)) * y.x() * y.y() + S(0, 0) * y.y() * y.y()) /
         det;
}

}  // namespace

bool TrackerParams::Validate(std::string* error) const {
  auto fail = [&](const std::string& msg) {
    if (error) *error = msg;
    return false;
  };
  const std::string range = params::Check(*this);
  if (!range.empty()) return fail(range);
  if (!(max_range_m > min_range_m)) return fail("min_range_m must be < max_range_m [m]");
  if (!(min_meas_sigma_m <= default_meas_sigma_m)) return fail("min_meas_sigma_m must be <= default_meas_sigma_m [m]");
  if (confirm_m > confirm_n) return fail("confirm_m must be in [1, confirm_n]");
  if (!(delete_existence < initial_existence)) return fail("delete_existence must be < initial_existence");
  if (!(delete_range_m >= max_range_m)) return fail("delete_range_m must be >= max_range_m [m]");
  if (!(max_abs_coordinate_m > max_range_m)) return fail("max_abs_coordinate_m must be > max_range_m [m]");
  return true;
}

Tracker::Tracker(const TrackerParams& params) : params_(params) {
  std::string why;
  if (!params_.Validate(&why)) throw Error("landmark tracker parameters: " + why);
  // P_G for a chi-square gate with 2 dof: CDF = 1 - exp(-gamma / 2).
  pd_pg_ = params_.detection_prob * (1.0 - std::exp(-0.5 * params_.gate_chi2));
  const size_t nt = static_cast<size_t>(params_.max_tracks);
  const size_t nd = static_cast<size_t>(params_.max_detections);
  tracks_.reserve(nt);
  dets_.reserve(nd);
  track_in_view_.reserve(nt);
  track_to_det_.reserve(nt);
  det_to_track_.reserve(nd);
  det_in_confirmed_gate_.reserve(nd);
  gated_tracks_.reserve(nt);
  gated_dets_.reserve(nd);
  det_col_.reserve(nd);
  assignment_.reserve(nt);
  report_.detection_track_id.reserve(nd);
}

bool Tracker::InView(const SE2& T_odom_body, const Eigen::Vector2d& p_odom) const {
  const Eigen::Vector2d q = T_odom_body.Inverse() * p_odom;
  const double r = q.norm();
  if (r < params_.min_range_m || r > params_.max_range_m) return false;
  return std::abs(std::atan2(q.y(), q.x())) <= params_.half_fov_rad;
}

const StepReport& Tracker::Step(const ObservationSet& obs, const MotionInput& motion) {
  {  // reset, keeping the id buffer's capacity (no allocation in steady state)
    std::vector<int32_t> ids;
    ids.swap(report_.detection_track_id);
    report_ = StepReport{};
    ids.swap(report_.detection_track_id);
  }
  report_.num_detections = static_cast<int>(obs.detections.size());
  report_.detection_track_id.assign(obs.detections.size(), -1);
  counters_.scans++;
  counters_.detections += report_.num_detections;

  const SE2& T = motion.T_odom_body;
  const bool pose_ok = Finite(T.x) && Finite(T.y) && Finite(T.theta) &&
                       std::abs(T.x) < params_.max_abs_coordinate_m &&
                       std::abs(T.y) < params_.max_abs_coordinate_m && FiniteMatrix(motion.cov_rel) &&
                       motion.cov_rel.diagonal().minCoeff() >= 0.0;
  if (!pose_ok) {
    report_.status = StepStatus::kBadPose;
  } else if (have_last_utime_ && obs.utime < last_utime_) {
    report_.status = StepStatus::kTimeReversed;
  }
  if (report_.status != StepStatus::kOk) {
    counters_.scans_skipped++;
    report_.num_tracks = static_cast<int>(tracks_.size());
    for (const Track& t : tracks_) report_.num_confirmed += t.confirmed ? 1 : 0;
    return report_;
  }

  Predict(motion);
  report_.num_valid = PrepareDetections(obs, T);
  GateAndAssign();
  UpdateTracks(obs, T);
  BirthTracks(obs);
  DeleteTracks(T);

  last_utime_ = obs.utime;
  have_last_utime_ = true;
  last_pose_ = T;
  report_.num_tracks = static_cast<int>(tracks_.size());
  for (const Track& t : tracks_) report_.num_confirmed += t.confirmed ? 1 : 0;
  return report_;
}

void Tracker::Predict(const MotionInput& motion) {
  // Static landmarks: the mean does not move. The odometry drift accumulated since the last
  // scan displaces every landmark in the odometry frame by G e (motion.hpp); its covariance
  // grows with the lever arm, so far landmarks become more uncertain under heading error.
  const bool drift = params_.use_motion_noise && have_last_utime_;
  const Eigen::Matrix2d q_iso = params_.process_noise_m2_per_scan * Eigen::Matrix2d::Identity();
  Eigen::Matrix3d cov_rel = motion.cov_rel;
  if (drift) {
    const double len = (motion.T_odom_body.translation() - last_pose_.translation()).norm();
    const double s_t = params_.extra_motion_sigma_rel * len, s_h = params_.extra_motion_sigma_heading_per_m * len;
    cov_rel.diagonal() += Eigen::Vector3d(s_t * s_t, s_t * s_t, s_h * s_h);
  }
  for (Track& t : tracks_) {
    t.existence *= params_.survival_prob;
    t.observed = false;
    t.cov_odom += q_iso;
    if (drift) {
      const Eigen::Matrix<double, 2, 3> G = DriftJacobian(last_pose_, motion.T_odom_body, t.p_odom);
      t.cov_odom += G * cov_rel * G.transpose();
    }
    t.cov_odom = 0.5 * (t.cov_odom + t.cov_odom.transpose());
  }
}

int Tracker::PrepareDetections(const ObservationSet& obs, const SE2& T_odom_body) {
  dets_.clear();
  const Eigen::Matrix2d Rot = T_odom_body.rotation();
  const double lim = params_.max_abs_coordinate_m;
  for (size_t i = 0; i < obs.detections.size(); ++i) {
    const Detection& d = obs.detections[i];
    if (!Finite(d.x_body_m) || !Finite(d.y_body_m) || std::abs(d.x_body_m) > lim ||
        std::abs(d.y_body_m) > lim || !d.cov_body.allFinite() || std::isnan(d.width_m) ||
        std::isnan(d.height_m) || std::isinf(d.width_m) || std::isinf(d.height_m) ||
        d.width_m > lim || d.height_m > lim) {
      counters_.invalid_detections++;
      continue;
    }
    if (d.class_id < 0 || d.class_id >= params_.num_classes) {
      counters_.bad_class++;
      continue;
    }
    if (static_cast<int>(dets_.size()) >= params_.max_detections) {
      counters_.dropped_detections++;
      continue;
    }
    Eigen::Matrix2d R_body;
    if (!ConditionCovariance(d.cov_body, params_.min_meas_sigma_m, &R_body)) {
      counters_.cov_defaulted++;
      R_body = params_.default_meas_sigma_m * params_.default_meas_sigma_m * Eigen::Matrix2d::Identity();
    }
    ValidDetection v;
    v.index = static_cast<int>(i);
    v.class_id = d.class_id;
    v.z_body = Eigen::Vector2d(d.x_body_m, d.y_body_m);
    v.z_odom = T_odom_body * v.z_body;
    v.R_odom = Rot * R_body * Rot.transpose();
    dets_.push_back(v);
  }
  return static_cast<int>(dets_.size());
}

void Tracker::GateAndAssign() {
  const int nt = static_cast<int>(tracks_.size());
  const int nd = static_cast<int>(dets_.size());
  track_to_det_.assign(static_cast<size_t>(nt), -1);
  det_to_track_.assign(static_cast<size_t>(nd), -1);
  det_in_confirmed_gate_.assign(static_cast<size_t>(nd), 0);
  if (nt == 0 || nd == 0) return;

  // Full gated distance matrix first (cheap: 2x2 closed forms), then the assignment only over
  // the tracks and detections that have at least one gated partner.
  scratch_.resize(static_cast<size_t>(nt) * nd);
  double* full = scratch_.data();
  gated_tracks_.clear();
  det_col_.assign(static_cast<size_t>(nd), -1);
  for (int i = 0; i < nt; ++i) {
    const Track& t = tracks_[i];
    bool any = false;
    for (int j = 0; j < nd; ++j) {
      double& c = full[static_cast<size_t>(i) * nd + j];
      c = kForbiddenCost;
      if (t.class_id != dets_[j].class_id) continue;  // classes must match
      const Eigen::Vector2d y = dets_[j].z_odom - t.p_odom;
      const Eigen::Matrix2d S = t.cov_odom + dets_[j].R_odom;
      double det = 0.0;
      const double d2 = Mahalanobis2(y, S, &det);
      if (!(d2 < params_.gate_chi2)) continue;
      if (t.confirmed) det_in_confirmed_gate_[j] = 1;
      c = d2;
      any = true;
      det_col_[j] = 0;
    }
    if (any) gated_tracks_.push_back(i);
  }
  if (gated_tracks_.empty()) return;
  gated_dets_.clear();
  for (int j = 0; j < nd; ++j) {
    if (det_col_[j] < 0) continue;
    det_col_[j] = static_cast<int>(gated_dets_.size());
    gated_dets_.push_back(j);
  }
  const int rows = static_cast<int>(gated_tracks_.size());
  const int cols = static_cast<int>(gated_dets_.size());
  cost_.resize(static_cast<size_t>(rows) * cols);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      cost_[static_cast<size_t>(r) * cols + c] =
          full[static_cast<size_t>(gated_tracks_[r]) * nd + gated_dets_[c]];
    }
  }
  // Miss cost = the gate: any gated pair (d² < gate) beats leaving the track unassigned, and the
  // total summed d² over the one-to-one assignment is minimised (global nearest neighbour).
  if (params_.association == Association::kHungarian) {
    SolveAssignment(cost_, rows, cols, params_.gate_chi2, &assignment_, &scratch_hungarian_,
                    &scratch_int_);
  } else {
    SolveGreedy(cost_, rows, cols, params_.gate_chi2, &assignment_, &scratch_int_);
  }
  for (int r = 0; r < rows; ++r) {
    if (assignment_[r] < 0) continue;
    const int i = gated_tracks_[r], j = gated_dets_[assignment_[r]];
    track_to_det_[i] = j;
    det_to_track_[j] = i;
  }
}

void Tracker::UpdateTracks(const ObservationSet& obs, const SE2& T_odom_body) {
  const double pd = params_.detection_prob;
  const double lambda = params_.clutter_density;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    Track& t = tracks_[i];
    const int j = track_to_det_[i];
    if (j < 0) {
      if (!InView(T_odom_body, t.p_odom)) continue;
      // Missed inside the view: r' = r (1 - PD PG) / (1 - r PD PG).
      t.in_view_scans++;
      t.consecutive_misses++;
      const double den = 1.0 - t.existence * pd_pg_;
      if (den > 0.0) t.existence = ClampExistence(t.existence * (1.0 - pd_pg_) / den);
      continue;
    }
    const ValidDetection& v = dets_[j];
    const Eigen::Vector2d y = v.z_odom - t.p_odom;
    const Eigen::Matrix2d S = t.cov_odom + v.R_odom;
    const Eigen::Matrix2d S_inv = S.inverse();
    const double d2 = y.dot(S_inv * y);
    // Linear Kalman update with the Joseph form (stays symmetric positive definite).
    const Eigen::Matrix2d K = t.cov_odom * S_inv;
    const Eigen::Matrix2d IK = Eigen::Matrix2d::Identity() - K;
    t.p_odom += K * y;
    t.cov_odom = IK * t.cov_odom * IK.transpose() + K * v.R_odom * K.transpose();
    t.cov_odom = 0.5 * (t.cov_odom + t.cov_odom.transpose());
    // Existence, one gated measurement (IPDA with hard association): hypotheses "detected",
    // "exists but missed, measurement is clutter", "does not exist, clutter":
    //   r' = r (PD g + (1 - PD PG) lambda) / (r PD g + (1 - r PD PG) lambda),  g = N(y; 0, S).
    const double g = std::exp(-0.5 * d2) / (2.0 * M_PI * std::sqrt(S.determinant()));
    const double num = t.existence * (pd * g + (1.0 - pd_pg_) * lambda);
    const double den = t.existence * pd * g + (1.0 - t.existence * pd_pg_) * lambda;
    if (den > 0.0 && std::isfinite(num / den)) t.existence = ClampExistence(num / den);
    t.hits++;
    t.in_view_scans++;
    t.consecutive_misses = 0;
    t.observed = true;
    t.z_body_last = v.z_body;
    t.last_hit_utime = obs.utime;
    const Detection& d = obs.detections[v.index];
    if (d.width_m > 0.0) {
      t.width_sum_m += d.width_m;
      t.width_count++;
    }
    if (d.height_m > 0.0) {
      t.height_sum_m += d.height_m;
      t.height_count++;
    }
    if (!t.confirmed && t.hits >= params_.confirm_m) {
      t.confirmed = true;
      counters_.confirmations++;
    }
    report_.detection_track_id[v.index] = t.id;
    report_.num_associated++;
    counters_.associations++;
  }
}

void Tracker::BirthTracks(const ObservationSet& obs) {
  for (size_t j = 0; j < dets_.size(); ++j) {
    if (det_to_track_[j] >= 0) continue;
    // An unassigned detection inside a confirmed track's gate is far more likely a duplicate
    // or clutter next to that landmark than a new landmark within ~3 sigma of it.
    if (det_in_confirmed_gate_[j]) {
      counters_.births_suppressed++;
      continue;
    }
    if (static_cast<int>(tracks_.size()) >= params_.max_tracks) {
      counters_.births_dropped++;
      continue;
    }
    const ValidDetection& v = dets_[j];
    const Detection& d = obs.detections[v.index];
    Track t;
    t.id = next_id_;
    next_id_ = next_id_ == INT32_MAX ? 0 : next_id_ + 1;
    t.class_id = d.class_id;
    t.p_odom = v.z_odom;
    t.cov_odom = v.R_odom;
    t.existence = params_.initial_existence;
    t.hits = 1;
    t.in_view_scans = 1;
    t.observed = true;
    t.z_body_last = v.z_body;
    if (d.width_m > 0.0) {
      t.width_sum_m = d.width_m;
      t.width_count = 1;
    }
    if (d.height_m > 0.0) {
      t.height_sum_m = d.height_m;
      t.height_count = 1;
    }
    t.birth_utime = obs.utime;
    t.last_hit_utime = obs.utime;
    t.confirmed = params_.confirm_m <= 1;
    if (t.confirmed) counters_.confirmations++;
    tracks_.push_back(t);
    report_.detection_track_id[v.index] = t.id;
    report_.num_births++;
    counters_.births++;
  }
}

void Tracker::DeleteTracks(const SE2& T_odom_body) {
  size_t k = 0;
  while (k < tracks_.size()) {
    const Track& t = tracks_[k];
    bool del = true;
    if ((t.p_odom - T_odom_body.translation()).norm() > params_.delete_range_m) {
      counters_.deleted_range++;
    } else if (!t.confirmed && t.in_view_scans >= params_.confirm_n) {
      counters_.deleted_tentative++;  // M-of-N decided within the first N in-view scans
    } else if (t.confirmed && t.consecutive_misses >= params_.max_consecutive_misses) {
      counters_.deleted_misses++;
    } else if (t.existence < params_.delete_existence) {
      counters_.deleted_existence++;
    } else {
      del = false;
    }
    if (del) {
      tracks_[k] = tracks_.back();  // order is not part of the contract
      tracks_.pop_back();
      report_.num_deleted++;
    } else {
      ++k;
    }
  }
}

}  // namespace maploc::landmarks
