#include "maploc/mcl/pathmap/pathmap_mcl.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "maploc/common/error.hpp"

namespace maploc::pathmap {
namespace {
constexpr double kDegToRad = M_PI / 180.0;
bool Fail(std::string* error, const std::string& msg) {
  if (error) *error = msg;
  return false;
}
}  // namespace

bool PathMapMclParams::Validate(std::string* error) const {
  const std::string e = params::Check(*this);
  if (!e.empty()) return Fail(error, "pathmap " + e);
  if (!(update_distance_m >= keyframe_distance_m))
    return Fail(error, "pathmap update_distance_m must be >= keyframe_distance_m [m]");
  if (!(trajectory_spacing_m >= keyframe_distance_m))
    return Fail(error, "pathmap trajectory_spacing_m must be >= keyframe_distance_m [m]");
  return true;
}

PathMapMcl::PathMapMcl(const PathMapMclParams& params, std::shared_ptr<const PathMapIndex> map)
    : params_(params), map_(std::move(map)), rng_(params.seed) {
  std::string err;
  if (!params_.Validate(&err)) throw Error(err);
  if (!map_) throw Error("pathmap filter: no Path-Map index");
  const size_t n = static_cast<size_t>(params_.num_particles);
  particles_.resize(n);
  resampled_.resize(n);
  weights_.resize(n);
  const size_t kf_cap =
      2 * static_cast<size_t>(std::ceil(params_.trajectory_length_m / params_.keyframe_distance_m)) + 8;
  keyframes_.resize(kf_cap);
  const size_t win = static_cast<size_t>(std::ceil(params_.trajectory_length_m / params_.trajectory_spacing_m)) + 2;
  window_T_cur_k_.reserve(win);
  window_alpha_.reserve(win);
  landmarks_.reserve(256);
  scratch_.Reserve(256, params_.measurement.knn);
  size_t table = 16;
  while (table < 2 * n) table *= 2;
  mode_bin_w_.resize(table);
  mode_bin_key_.resize(table);
  mode_bins_.resize(n);
  AddKeyframe();
}

void PathMapMcl::Weights(std::vector<double>* w) const {
  w->resize(particles_.size());
  double sum = 0.0;
  for (size_t i = 0; i < particles_.size(); ++i) sum += (*w)[i] = std::exp(particles_[i].log_w);
  for (double& v : *w) v = sum > 0.0 ? v / sum : 1.0 / static_cast<double>(w->size());
}

bool PathMapMcl::InitFromGnss(const GnssPrior& g) {
  Eigen::LLT<Eigen::Matrix2d> llt(g.cov);
  if (!std::isfinite(g.x) || !std::isfinite(g.y) || !g.cov.allFinite() || llt.info() != Eigen::Success ||
      (g.has_heading && (!std::isfinite(g.heading_rad) || !(g.heading_std_rad >= 0.0)))) {
    ++counters_.bad_gnss;
    return false;
  }
  const Eigen::Matrix2d L = llt.matrixL();
  const double sh = params_.init_heading_std_deg * kDegToRad;
  for (Particle& p : particles_) {
    const Eigen::Vector2d e = L * Eigen::Vector2d(Gaussian(), Gaussian());
    p.x = g.x + e.x();
    p.y = g.y + e.y();
    if (g.has_heading) {
      p.theta = WrapAngle(g.heading_rad + g.heading_std_rad * Gaussian());
    } else {
      // Oriented Path-Map: the nearest segment's direction; uniform if none is in range.
      const PathMatch m = map_->NearestPosition(p.x, p.y);
      p.theta = m.found ? WrapAngle(m.heading_rad + sh * Gaussian()) : WrapAngle(2.0 * M_PI * uniform_(rng_));
    }
    p.log_w = 0.0;
  }
  state_ = FilterState::kOk;
  distance_at_update_m_ = distance_m_;
  ComputeEstimate();
  return true;
}

void PathMapMcl::InitUniform() {
  const double total = map_->total_length_m();
  const double sh = params_.init_heading_std_deg * kDegToRad;
  const double sl = params_.init_lateral_std_m;
  for (Particle& p : particles_) {
    const SE2 q = map_->PoseAtArcLength(total * uniform_(rng_));
    const double lateral = sl * Gaussian();
    p.x = q.x - std::sin(q.theta) * lateral;
    p.y = q.y + std::cos(q.theta) * lateral;
    p.theta = WrapAngle(q.theta + sh * Gaussian());
    p.log_w = 0.0;
  }
  state_ = FilterState::kOk;
  distance_at_update_m_ = distance_m_;
  ComputeEstimate();
}

void PathMapMcl::AddKeyframe() {
  const size_t cap = keyframes_.size();
  kf_head_ = (kf_head_ + 1) % cap;
  keyframes_[kf_head_] = {T_odom_body_, distance_m_};
  kf_count_ = std::min(kf_count_ + 1, cap);
  ++counters_.keyframes;
}

void PathMapMcl::Predict(const OdometryStep& u) {
  Eigen::Matrix3d cov = u.cov;
  if (!cov.allFinite() || cov(0, 0) < 0.0 || cov(1, 1) < 0.0 || cov(2, 2) < 0.0) {
    ++counters_.bad_covariance;
    cov.setZero();
  }
  if (!params_.use_input_covariance) cov.setZero();
  const double dist = std::hypot(u.delta.x, u.delta.y);
  const double a = params_.trans_noise_per_m * dist, f = params_.trans_noise_floor_m;
  const double b = params_.heading_noise_deg_per_m * kDegToRad * dist, g = params_.heading_noise_floor_deg * kDegToRad;
  // Diagonal noise only: the cross terms of a VO covariance are small against the per-metre terms.
  const double sx = std::sqrt(cov(0, 0) + a * a + f * f), sy = std::sqrt(cov(1, 1) + a * a + f * f);
  const double st = std::sqrt(cov(2, 2) + b * b + g * g);
  if (state_ == FilterState::kOk) {
    for (Particle& p : particles_) {
      const double dx = u.delta.x + sx * Gaussian(), dy = u.delta.y + sy * Gaussian();
      const double dt = u.delta.theta + st * Gaussian();
      const double c = std::cos(p.theta), s = std::sin(p.theta);
      p.x += c * dx - s * dy;
      p.y += s * dx + c * dy;
      p.theta = WrapAngle(p.theta + dt);
    }
  }
  T_odom_body_ = T_odom_body_ * u.delta;
  distance_m_ += dist;
  const Keyframe& last = keyframes_[kf_head_];
  if (distance_m_ - last.distance_m >= params_.keyframe_distance_m ||
      std::abs(WrapAngle(T_odom_body_.theta - last.T_odom_body.theta)) >= params_.keyframe_angle_deg * kDegToRad)
    AddKeyframe();
}

void PathMapMcl::BuildTrajectoryWindow() {
  // Poses every trajectory_spacing_m back along the keyframes, excluding the current pose (it
  // is handled with the eq. 7 match), with alpha_k = exp(-delta_k / L) (eq. 8).
  window_T_cur_k_.clear();
  window_alpha_.clear();
  const SE2 T_cur_odom = T_odom_body_.Inverse();
  const size_t cap = keyframes_.size();
  const size_t max_points = window_T_cur_k_.capacity();
  double next_delta = params_.trajectory_spacing_m;
  for (size_t j = 0; j < kf_count_ && window_T_cur_k_.size() < max_points; ++j) {
    const Keyframe& kf = keyframes_[(kf_head_ + cap - j) % cap];
    const double delta = distance_m_ - kf.distance_m;
    if (delta > params_.trajectory_length_m) break;
    if (delta + 1e-9 < next_delta) continue;
    window_T_cur_k_.push_back(T_cur_odom * kf.T_odom_body);
    window_alpha_.push_back(std::exp(-delta / params_.measurement.decay_length_m));
    next_delta = delta + params_.trajectory_spacing_m;
  }
}

void PathMapMcl::Weight(const LandmarkObs* lms, size_t n, double travelled_m) {
  const MeasurementParams& mp = params_.measurement;
  // Cloud covariance P_t of eq. 7 from the predicted, weighted particles.
  Weights(&weights_);
  double mx = 0, my = 0, mc = 0, ms = 0;
  for (size_t i = 0; i < particles_.size(); ++i) {
    mx += weights_[i] * particles_[i].x;
    my += weights_[i] * particles_[i].y;
    mc += weights_[i] * std::cos(particles_[i].theta);
    ms += weights_[i] * std::sin(particles_[i].theta);
  }
  const double mt = std::atan2(ms, mc);
  Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < particles_.size(); ++i) {
    const Eigen::Vector3d e(particles_[i].x - mx, particles_[i].y - my, WrapAngle(particles_[i].theta - mt));
    P += weights_[i] * e * e.transpose();
  }
  const NodePoseModel model = MakeNodePoseModel(P, mp);

  const double node_gain = std::min(1.0, travelled_m / params_.update_distance_m);
  const double traj_gain = params_.trajectory_evidence_gain * travelled_m / mp.decay_length_m;
  const double inv_2s2 = 1.0 / (2.0 * mp.path_sigma_m * mp.path_sigma_m);
  if (params_.use_trajectory) BuildTrajectoryWindow();
  const bool use_lm = params_.use_landmarks && n > 0;
  size_t best_assoc = 0;
  double best_lw = -std::numeric_limits<double>::infinity();
  for (Particle& p : particles_) {
    const SE2 x(p.x, p.y, p.theta);
    const PathMatch match = map_->Nearest(p.x, p.y, p.theta);
    double lw = 0.0;
    if (params_.use_node_pose) lw += node_gain * NodePoseLogLikelihood(x, match, model, mp);
    if (params_.use_trajectory) {
      // k = 1 of eq. 8 is the current pose itself (alpha = 1), then the window.
      const double d0 = match.found ? std::min(match.distance_m, mp.distance_truncation_m) : mp.distance_truncation_m;
      const double sum = d0 * d0 + TrajectorySquaredDistanceSum(x, window_T_cur_k_.data(), window_alpha_.data(),
                                                                window_T_cur_k_.size(), *map_, mp);
      lw -= traj_gain * sum * inv_2s2;
    }
    size_t assoc = 0;
    if (use_lm) {
      const int32_t limit = match.found ? map_->NodeFeatureCount(match.node) : 0;
      lw += LandmarkLogLikelihood(x, lms, n, limit, *map_, mp, &scratch_, &assoc);
    }
    if (!std::isfinite(lw)) lw = -std::numeric_limits<double>::infinity();
    p.log_w += lw;
    if (p.log_w > best_lw) {
      best_lw = p.log_w;
      best_assoc = assoc;
    }
  }
  estimate_.num_associated = static_cast<int>(best_assoc);
  ++counters_.updates;
  if (use_lm) ++counters_.landmark_updates;
}

void PathMapMcl::NormalizeAndMaybeResample() {
  double mx = -std::numeric_limits<double>::infinity();
  for (const Particle& p : particles_)
    if (p.log_w > mx) mx = p.log_w;
  if (!std::isfinite(mx)) {
    ++counters_.weight_collapse;
    for (Particle& p : particles_) p.log_w = 0.0;
    mx = 0.0;
  }
  double sum = 0.0, sum2 = 0.0;
  for (size_t i = 0; i < particles_.size(); ++i) {
    Particle& p = particles_[i];
    p.log_w -= mx;
    weights_[i] = std::exp(p.log_w);
    sum += weights_[i];
  }
  for (size_t i = 0; i < particles_.size(); ++i) {
    weights_[i] /= sum;
    sum2 += weights_[i] * weights_[i];
  }
  estimate_.ess = 1.0 / sum2;
  if (estimate_.ess >= params_.resample_ess_fraction * static_cast<double>(particles_.size())) return;
  // Low-variance (systematic) resampling: one uniform offset, N equally spaced pointers.
  const size_t n = particles_.size();
  const double step = 1.0 / static_cast<double>(n);
  const double r = uniform_(rng_) * step;
  double c = weights_[0];
  size_t i = 0;
  for (size_t m = 0; m < n; ++m) {
    const double u = r + static_cast<double>(m) * step;
    while (u > c && i + 1 < n) c += weights_[++i];
    resampled_[m] = particles_[i];
    resampled_[m].log_w = 0.0;
  }
  particles_.swap(resampled_);
  ++counters_.resamples;
}

void PathMapMcl::ComputeEstimate() {
  const size_t n = particles_.size();
  Weights(&weights_);
  // Weight histogram over (cell_x, cell_y, heading quadrant) in an open-addressing table.
  const size_t mask = mode_bin_key_.size() - 1;
  std::fill(mode_bin_key_.begin(), mode_bin_key_.end(), std::numeric_limits<int64_t>::min());
  std::fill(mode_bin_w_.begin(), mode_bin_w_.end(), 0.0);
  size_t best = 0;
  for (size_t i = 0; i < n; ++i) {
    const Particle& p = particles_[i];
    const int64_t cx = static_cast<int64_t>(std::floor(p.x / params_.mode_cell_m));
    const int64_t cy = static_cast<int64_t>(std::floor(p.y / params_.mode_cell_m));
    const int64_t q = static_cast<int64_t>(std::floor((p.theta + M_PI) / (0.5 * M_PI))) & 3;
    const int64_t key = ((cx & 0x1fffffff) << 31) | ((cy & 0x1fffffff) << 2) | q;
    size_t h = static_cast<size_t>((static_cast<uint64_t>(key) * 0x9E3779B97F4A7C15ull) >> 20) & mask;
    while (mode_bin_key_[h] != key && mode_bin_key_[h] != std::numeric_limits<int64_t>::min()) h = (h + 1) & mask;
    mode_bin_key_[h] = key;
    mode_bin_w_[h] += weights_[i];
    mode_bins_[i] = static_cast<int>(h);
    if (mode_bin_w_[h] > mode_bin_w_[best]) best = h;
  }
  // Seed: weighted mean of the best bin; then the mode: particles near the seed.
  double sx = 0, sy = 0, sc = 0, ss = 0, sw = 0;
  for (size_t i = 0; i < n; ++i) {
    if (mode_bins_[i] != static_cast<int>(best)) continue;
    const Particle& p = particles_[i];
    sx += weights_[i] * p.x;
    sy += weights_[i] * p.y;
    sc += weights_[i] * std::cos(p.theta);
    ss += weights_[i] * std::sin(p.theta);
    sw += weights_[i];
  }
  if (!(sw > 0.0)) {
    estimate_.valid = false;
    return;
  }
  const double seed_x = sx / sw, seed_y = sy / sw, seed_t = std::atan2(ss, sc);
  const double r2 = params_.mode_radius_m * params_.mode_radius_m, hmax = params_.mode_heading_deg * kDegToRad;
  sx = sy = sc = ss = sw = 0;
  for (size_t i = 0; i < n; ++i) {
    const Particle& p = particles_[i];
    const double dx = p.x - seed_x, dy = p.y - seed_y;
    if (dx * dx + dy * dy > r2 || std::abs(WrapAngle(p.theta - seed_t)) > hmax) continue;
    sx += weights_[i] * p.x;
    sy += weights_[i] * p.y;
    sc += weights_[i] * std::cos(p.theta);
    ss += weights_[i] * std::sin(p.theta);
    sw += weights_[i];
  }
  const double ex = sx / sw, ey = sy / sw, et = std::atan2(ss, sc);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const Particle& p = particles_[i];
    const double dx = p.x - seed_x, dy = p.y - seed_y;
    if (dx * dx + dy * dy > r2 || std::abs(WrapAngle(p.theta - seed_t)) > hmax) continue;
    const Eigen::Vector3d e(p.x - ex, p.y - ey, WrapAngle(p.theta - et));
    cov += (weights_[i] / sw) * e * e.transpose();
  }
  estimate_.valid = true;
  estimate_.T_map_body = SE2(ex, ey, et);
  estimate_.cov = cov;
  estimate_.mode_weight = sw;
  const PathMatch m = map_->Nearest(ex, ey, et);
  estimate_.path_distance_m = m.found ? m.distance_m : -1.0;
  if (!m.found) ++counters_.out_of_map;
}

void PathMapMcl::ApplyPositionLikelihood(double x, double y, double sigma_m) {
  if (state_ != FilterState::kOk || !std::isfinite(x) || !std::isfinite(y) || !(sigma_m > 0.0)) {
    ++counters_.bad_gnss;
    return;
  }
  const double inv = 1.0 / (2.0 * sigma_m * sigma_m), floor = std::exp(-0.5 * params_.measurement.gate_chi2);
  for (Particle& p : particles_) {
    const double d2 = (p.x - x) * (p.x - x) + (p.y - y) * (p.y - y);
    p.log_w += std::log(std::exp(-d2 * inv) + floor);
  }
  NormalizeAndMaybeResample();
  ComputeEstimate();
}

const PathMapEstimate& PathMapMcl::Step(const OdometryStep& u, const LandmarkObs* lms, size_t num_landmarks) {
  ++counters_.steps;
  const bool odom_ok = std::isfinite(u.delta.x) && std::isfinite(u.delta.y) && std::isfinite(u.delta.theta);
  if (!odom_ok) ++counters_.bad_odometry;
  else Predict(u);
  if (state_ != FilterState::kOk) {
    ++counters_.not_initialized;
    estimate_.valid = false;
    return estimate_;
  }
  // Keep only finite landmark observations (copied: the caller's buffer is not ours to edit).
  landmarks_.clear();
  for (size_t i = 0; i < num_landmarks && lms; ++i) {
    const LandmarkObs& z = lms[i];
    if (!std::isfinite(z.x_body_m) || !std::isfinite(z.y_body_m) || !z.cov_body.allFinite() ||
        !(z.cov_body(0, 0) > 0.0) || !(z.cov_body.determinant() > 0.0)) {
      ++counters_.bad_landmarks;
      continue;
    }
    if (landmarks_.size() < landmarks_.capacity()) landmarks_.push_back(z);
  }
  // Weight after update_distance_m of travel, or with landmarks after one keyframe distance;
  // a standing vehicle is not re-weighted (the same evidence would be counted again).
  const double travelled = distance_m_ - distance_at_update_m_;
  const bool due = travelled >= params_.update_distance_m ||
                   (!landmarks_.empty() && travelled >= params_.keyframe_distance_m);
  if (due) {
    Weight(landmarks_.data(), landmarks_.size(), travelled);
    distance_at_update_m_ = distance_m_;
    NormalizeAndMaybeResample();
  }
  ComputeEstimate();
  return estimate_;
}

}  // namespace maploc::pathmap
