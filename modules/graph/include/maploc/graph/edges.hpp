#pragma once
// Error functions and analytic Jacobians of the edge types (algorithms.md §5.1). Jacobians are
// taken with respect to the additive update of (x, y, theta) and (x, y), the parametrisation the
// solver's x (+) dx uses. Null Jacobian pointers are skipped. Checked against central differences
// in test/edges_test.cpp.
#include <Eigen/Core>

#include "maploc/common/se2.hpp"

namespace maploc::graph {

using Matrix23d = Eigen::Matrix<double, 2, 3>;

/// Odometry / loop edge, eq. (9), g2o EDGE_SE2 convention:
/// e = [ R_z^T (R_i^T (t_j - t_i) - t_z) ; wrap(theta_j - theta_i - theta_z) ].
Eigen::Vector3d OdometryError(const SE2& x_i, const SE2& x_j, const SE2& z_i_j,
                              Eigen::Matrix3d* J_i, Eigen::Matrix3d* J_j);
/// The same with cos/sin of theta_z precomputed (the solver caches them per edge).
Eigen::Vector3d OdometryError(const SE2& x_i, const SE2& x_j, const SE2& z_i_j, double cos_z, double sin_z,
                              Eigen::Matrix3d* J_i, Eigen::Matrix3d* J_j);

/// Wraps an angle difference of already-wrapped angles to (-pi, pi] without fmod.
inline double WrapSmallAngle(double a) {
  if (a > 4 * M_PI || a < -4 * M_PI) return WrapAngle(a);
  while (a > M_PI) a -= 2 * M_PI;
  while (a <= -M_PI) a += 2 * M_PI;
  return a;
}

/// An SE2 from values that are already wrapped (skips the constructor's fmod).
inline SE2 UnwrappedSE2(double x, double y, double theta) {
  SE2 T;
  T.x = x;
  T.y = y;
  T.theta = theta;
  return T;
}

/// Pose-landmark edge, eq. (10), g2o EDGE_SE2_XY: e = R_i^T (l_j - t_i) - z.
Eigen::Vector2d PoseLandmarkError(const SE2& x_i, const Eigen::Vector2d& l_j,
                                  const Eigen::Vector2d& z_i_j, Matrix23d* J_i,
                                  Eigen::Matrix2d* J_j);

/// Global pose prior (MCL offset constraint), eq. (11): e = [ t_i - t_z ; wrap(theta_i - theta_z) ].
Eigen::Vector3d PosePriorError(const SE2& x_i, const SE2& z, Eigen::Matrix3d* J_i);

/// Landmark-to-map-feature constraint, eq. (12): e = l_j - f.
Eigen::Vector2d PointPriorError(const Eigen::Vector2d& l_j, const Eigen::Vector2d& f,
                                Eigen::Matrix2d* J_j);

}  // namespace maploc::graph
