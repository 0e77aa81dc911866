#include "maploc/sim/landmark_simulator.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

namespace maploc::landmarks {

Simulator::Simulator(const SimParams& params) : params_(params), rng_(params.seed) {
  std::uniform_real_distribution<double> along(0.0, params_.corridor_length_m);
  std::uniform_real_distribution<double> offset(params_.corridor_min_offset_m, params_.corridor_max_offset_m);
  std::uniform_int_distribution<int> side(0, 1);
  std::uniform_int_distribution<int> cls(1, std::max(1, params_.num_classes - 1));
  std::uniform_real_distribution<double> width(0.1, 0.8);
  // Place landmarks along the noise-free path so that they line the road however it curves.
  const double step_m = std::max(1e-3, params_.speed_mps * params_.scan_period_s);
  const int n_path = params_.num_landmarks > 0 ? static_cast<int>(params_.corridor_length_m / step_m) + 2 : 1;
  std::vector<SE2> path;
  path.reserve(n_path);
  SE2 T;
  double t = 0.0;
  for (int i = 0; i < n_path; ++i) {
    path.push_back(T);
    const double w = params_.yaw_rate_amplitude_rps * std::sin(2.0 * M_PI * t / params_.yaw_rate_period_s);
    T = T * SE2(params_.speed_mps * params_.scan_period_s, 0.0, w * params_.scan_period_s);
    t += params_.scan_period_s;
  }
  for (int k = 0; k < params_.num_landmarks; ++k) {
    const double s = along(rng_);
    const int idx = std::min(n_path - 1, static_cast<int>(s / step_m));
    const double lateral = (side(rng_) ? 1.0 : -1.0) * offset(rng_);
    AddLandmark(path[idx] * Eigen::Vector2d(0.0, lateral), cls(rng_), width(rng_));
  }
}

int Simulator::AddLandmark(const Eigen::Vector2d& p_world, int class_id, double width_m) {
  landmarks_world_.push_back(p_world);
  classes_.push_back(class_id);
  widths_.push_back(width_m);
  alive_.push_back(1);
  return static_cast<int>(landmarks_world_.size()) - 1;
}

double Simulator::FovAreaM2() const {
  // Annular sector of opening 2 half_fov: half_fov (R² - r²).
  return params_.half_fov_rad * (params_.max_range_m * params_.max_range_m -
                                 params_.min_range_m * params_.min_range_m);
}

Eigen::Vector2d Simulator::LandmarkInOdom(int k) const {
  return T_odom_body_ * (T_world_body_.Inverse() * landmarks_world_[k]);
}

bool Simulator::LandmarkInView(int k) const {
  const Eigen::Vector2d q = T_world_body_.Inverse() * landmarks_world_[k];
  const double r = q.norm();
  return r >= params_.min_range_m && r <= params_.max_range_m &&
         std::abs(std::atan2(q.y(), q.x())) <= params_.half_fov_rad;
}

Eigen::Matrix2d Simulator::MeasurementCov(const Eigen::Vector2d& q_body) const {
  // Range / cross-range model of a ranging sensor, rotated into the body frame.
  const double r = q_body.norm();
  const double s_r = params_.sigma_range_m + params_.sigma_range_per_m * r;
  const double s_c = params_.sigma_range_m + params_.sigma_bearing_rad * r;
  const double b = std::atan2(q_body.y(), q_body.x());
  Eigen::Matrix2d Rot;
  Rot << std::cos(b), -std::sin(b), std::sin(b), std::cos(b);
  return Rot * Eigen::Vector2d(s_r * s_r, s_c * s_c).asDiagonal() * Rot.transpose();
}

Detection Simulator::MakeDetection(const Eigen::Vector2d& q_body, int class_id, double width_m) {
  std::normal_distribution<double> n01(0.0, 1.0);
  const Eigen::Matrix2d cov = MeasurementCov(q_body);
  const Eigen::Matrix2d L = cov.llt().matrixL();
  const Eigen::Vector2d z = q_body + L * Eigen::Vector2d(n01(rng_), n01(rng_));
  Detection d;
  d.x_body_m = z.x();
  d.y_body_m = z.y();
  d.cov_body = cov;
  d.class_id = class_id;
  d.width_m = std::max(0.01, width_m + params_.width_sigma_m * n01(rng_));
  d.height_m = -1.0;
  return d;
}

const SimScan& Simulator::Next() {
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  scan_.obs.detections.clear();
  scan_.origin.clear();
  scan_.motion.cov_rel.setZero();
  if (started_) {
    // True motion over one period; the odometry reports it with additive noise e, so that
    // true = estimated - e (the convention of motion.hpp's DriftJacobian).
    const double w = params_.yaw_rate_amplitude_rps * std::sin(2.0 * M_PI * t_s_ / params_.yaw_rate_period_s);
    const SE2 d_true(params_.speed_mps * params_.scan_period_s, 0.0, w * params_.scan_period_s);
    const double k = 1.0 + params_.odo_scale_bias;
    const SE2 d_est(k * d_true.x + params_.odo_sigma_xy_m * n01(rng_), k * d_true.y + params_.odo_sigma_xy_m * n01(rng_),
                    d_true.theta + params_.odo_sigma_heading_rad * n01(rng_));
    T_world_body_ = T_world_body_ * d_true;
    T_odom_body_ = T_odom_body_ * d_est;
    scan_.motion.cov_rel.diagonal() << params_.odo_sigma_xy_m * params_.odo_sigma_xy_m,
        params_.odo_sigma_xy_m * params_.odo_sigma_xy_m, params_.odo_sigma_heading_rad * params_.odo_sigma_heading_rad;
    t_s_ += params_.scan_period_s;
  }
  started_ = true;
  scan_.obs.utime = static_cast<int64_t>(std::llround(t_s_ * 1e6));
  scan_.motion.T_odom_body = T_odom_body_;
  scan_.T_world_body = T_world_body_;

  for (int k = 0; k < num_landmarks(); ++k) {
    if (!alive_[k] || !LandmarkInView(k) || u01(rng_) >= params_.detection_prob) continue;
    scan_.obs.detections.push_back(
        MakeDetection(T_world_body_.Inverse() * landmarks_world_[k], classes_[k], widths_[k]));
    scan_.origin.push_back(k);
  }
  // Poisson clutter, uniform over the annular sector (radius with density proportional to r).
  std::poisson_distribution<int> n_clutter(params_.clutter_density * FovAreaM2());
  const int nc = params_.clutter_density > 0.0 ? n_clutter(rng_) : 0;
  std::uniform_int_distribution<int> cls(1, std::max(1, params_.num_classes - 1));
  const double r0 = params_.min_range_m, r1 = params_.max_range_m;
  for (int c = 0; c < nc; ++c) {
    const double r = std::sqrt(r0 * r0 + u01(rng_) * (r1 * r1 - r0 * r0));
    const double b = (2.0 * u01(rng_) - 1.0) * params_.half_fov_rad;
    const Eigen::Vector2d q(r * std::cos(b), r * std::sin(b));
    Detection d = MakeDetection(q, cls(rng_), 0.3);
    // Clutter is not a landmark: place it exactly where drawn, but report a plausible covariance.
    d.x_body_m = q.x();
    d.y_body_m = q.y();
    scan_.obs.detections.push_back(d);
    scan_.origin.push_back(-1);
  }
  return scan_;
}

}  // namespace maploc::landmarks
