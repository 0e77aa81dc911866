#pragma once
// Stereo egomotion from 3-D points of the previous frame and their stereo observations in the
// current frame: Gauss-Newton on the reprojection error (Geiger et al., StereoScan, IV 2011, sec.
// III-B; algorithms.md 2.3), with the pose of the current camera in the previous camera frame,
// T_prev_cur, as the unknown. A point X_prev maps to X_cur = R^T (X_prev - t) (R, t of T_prev_cur).
//
// Perturbation (the meaning of every 6-vector and covariance in this module):
//   T(delta) = (t + delta_t, R Exp(delta_r)),  delta = (tx, ty, tz, rx, ry, rz),
// i.e. a translation increment in the previous frame and a rotation increment about the axes of
// the current camera. The order matches vo_delta_t.cov_6dof.
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "maploc/vo/camera_model.hpp"

namespace maploc::vo {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

struct StereoObservation {
  Eigen::Vector3d X_prev;  // point in the previous left camera frame [m]
  Eigen::Vector4d z;       // observed (u_left, v_left, u_right, v_right) in the current frame [px]
  double weight = 1.0;     // information weight of the observation [-]
};

Eigen::Matrix3d Skew(const Eigen::Vector3d& v);
/// Rotation matrix of a rotation vector (Rodrigues), exact to second order near zero.
Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& w);
/// T(delta) as defined above.
Eigen::Isometry3d Perturb(const Eigen::Isometry3d& T_prev_cur, const Vector6d& delta);

/// Triangulates a rectified stereo observation (u_left, v, u_right) into the left camera frame.
/// Returns false for a disparity <= min_disparity_px.
bool Triangulate(const CameraModel& cam, double u_left, double v, double u_right, double min_disparity_px,
                 Eigen::Vector3d* X);

/// Predicted (u_left, v_left, u_right, v_right) of a point in the current left camera frame.
Eigen::Vector4d ProjectStereo(const CameraModel& cam, const Eigen::Vector3d& X_cur);
/// d ProjectStereo / d X_cur.
Eigen::Matrix<double, 4, 3> ProjectStereoJacobian(const CameraModel& cam, const Eigen::Vector3d& X_cur);
/// Predicted observation of X_prev under T_prev_cur.
Eigen::Vector4d PredictObservation(const CameraModel& cam, const Eigen::Isometry3d& T_prev_cur,
                                   const Eigen::Vector3d& X_prev);
/// d PredictObservation(T(delta)) / d delta at delta = 0.
Eigen::Matrix<double, 4, 6> ObservationJacobian(const CameraModel& cam, const Eigen::Isometry3d& T_prev_cur,
                                                const Eigen::Vector3d& X_prev);

struct PoseSolverResult {
  Eigen::Isometry3d T_prev_cur = Eigen::Isometry3d::Identity();
  bool converged = false;   // max |delta| fell below eps before max_iterations
  int iterations = 0;
  int used = 0;             // observations with the point in front of both cameras
  double chi2 = 0.0;        // sum w |r|^2 at the solution [px^2]
  double rms_px = 0.0;      // RMS of the 4-D residual components over the used observations [px]
  Matrix6d information = Matrix6d::Zero();  // sum w J^T J at the solution [1/px^2 units]
};

/// Gauss-Newton from T_init over the observations obs[idx[i]] (all when idx is empty).
PoseSolverResult SolvePose(const CameraModel& cam, const std::vector<StereoObservation>& obs,
                           const std::vector<int>& idx, const Eigen::Isometry3d& T_init, int max_iterations,
                           double eps);

}  // namespace maploc::vo
