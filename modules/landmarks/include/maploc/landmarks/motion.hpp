#pragma once
// Planar motion algebra used by the tracker: first-order compounding of relative motions with
// their covariances, and the odometry-drift Jacobian that maps the relative-motion error into
// a landmark's apparent displacement in the odometry frame.
#include <Eigen/Core>

#include "maploc/common/se2.hpp"

namespace maploc::landmarks {

/// T_a_c = T_a_b * T_b_c with covariance J1 cov_ab J1^T + J2 cov_bc J2^T (independent errors;
/// J1, J2 of maploc::ComposeJacobians, Smith-Self-Cheeseman), symmetrised.
void Compound(const SE2& T_a_b, const Eigen::Matrix3d& cov_ab, const SE2& T_b_c,
              const Eigen::Matrix3d& cov_bc, SE2* T_a_c, Eigen::Matrix3d* cov_ac);

/// Odometry drift seen by a static landmark. The odometry frame is defined by the integrated
/// motion, so an error e in the relative motion T_prev_cur (coordinates of T_prev_cur in the
/// previous body frame, true = estimated - e) moves the landmark's position *expressed in the
/// odometry frame* by G e, with
///   G = [ R(theta_odom_prev) | S (p_odom - t_odom_cur) ],   S = [[0, -1], [1, 0]]
/// (first order; derived from p' = T_odom_cur T_true_cur^-1 T_odom_prev^-1 p). The tracker
/// adds G cov_rel G^T to each track's covariance as process noise.
Eigen::Matrix<double, 2, 3> DriftJacobian(const SE2& T_odom_prev, const SE2& T_odom_cur,
                                          const Eigen::Vector2d& p_odom);

/// The exact (non-linearised) apparent position used to check DriftJacobian: where the
/// landmark at p_odom appears in the odometry frame when the relative motion T_prev_cur
/// estimated as `T_prev_cur` was really `T_prev_cur - e`.
Eigen::Vector2d DriftedPoint(const SE2& T_odom_prev, const SE2& T_prev_cur,
                             const Eigen::Vector2d& p_odom, const Eigen::Vector3d& e);

}  // namespace maploc::landmarks
