#pragma once
// From 6-DoF camera motion to the planar motion of the vehicle used by MCL and the graph
// (algorithms.md 2.4c). Vehicle frame: x forward, y left, z up, heading counter-clockwise; KITTI
// camera frame: x right, y down, z forward. The camera is assumed mounted looking forward, so
// body = C cam with C = [[0,0,1],[-1,0,0],[0,-1,0]].
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "maploc/common/se2.hpp"
#include "maploc/vo/stereo_pose.hpp"

namespace maploc::vo {

/// Rotation taking camera-frame vectors to the vehicle frame.
Eigen::Matrix3d CameraToBody();

struct PlanarDelta {
  SE2 delta;                                              // T_prev_cur of the vehicle [m, rad]
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();   // of (dx, dy, dheading) [m^2, rad^2]
};

/// Planar projection: dx, dy from the translation, dheading = yaw of the rotation about the
/// vehicle's up axis (roll and pitch dropped). cov_6dof is over the perturbation of stereo_pose.hpp.
PlanarDelta ToPlanar(const Eigen::Isometry3d& T_prev_cur, const Matrix6d& cov_6dof);
/// d (dx, dy, dheading) / d delta at delta = 0 (perturbation of stereo_pose.hpp).
Eigen::Matrix<double, 3, 6> ToPlanarJacobian(const Eigen::Isometry3d& T_prev_cur);
/// The planar (dx, dy, dheading) of T_prev_cur as a vector.
Eigen::Vector3d PlanarVector(const Eigen::Isometry3d& T_prev_cur);

/// Integrated planar pose in the odometry frame with first-order covariance propagation:
/// P' = A P A^T + B Q B^T, A = d(p (+) d)/dp, B = d(p (+) d)/dd (maploc::ComposeJacobians).
class PlanarIntegrator {
 public:
  void Add(const PlanarDelta& d);
  void Reset() { *this = PlanarIntegrator(); }
  const SE2& pose() const { return pose_; }
  const Eigen::Matrix3d& covariance() const { return cov_; }
  double distance_m() const { return distance_m_; }

 private:
  SE2 pose_;
  Eigen::Matrix3d cov_ = Eigen::Matrix3d::Zero();
  double distance_m_ = 0.0;
};

}  // namespace maploc::vo
