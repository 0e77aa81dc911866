#pragma once
// Shared helpers of the vo tests: a KITTI-like camera, random poses (central differences:
// maploc/common/numeric_jacobian.hpp).
#include <random>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "maploc/vo/camera_model.hpp"
#include "maploc/vo/stereo_pose.hpp"

namespace maploc::vo::test {

inline CameraModel KittiLikeCamera() {
  CameraModel c;
  c.fx = c.fy = 707.0912;
  c.cx = 601.8873;
  c.cy = 183.1104;
  c.baseline_m = 0.5372;
  c.width = 1226;
  c.height = 370;
  return c;
}

inline Eigen::Isometry3d RandomPose(std::mt19937& rng, double t_scale, double r_scale) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = ExpSO3(Eigen::Vector3d(n(rng), n(rng), n(rng)) * r_scale);
  T.translation() = Eigen::Vector3d(n(rng), n(rng), n(rng)) * t_scale;
  return T;
}

}  // namespace maploc::vo::test
