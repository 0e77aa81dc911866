#pragma once
// Shared helpers of the vo tests: a KITTI-like camera, random poses, central differences.
#include <functional>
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

/// Central-difference Jacobian of f: R^m -> R^k at x (step h).
template <int K, int M>
Eigen::Matrix<double, K, M> NumericJacobian(const std::function<Eigen::Matrix<double, K, 1>(const Eigen::Matrix<double, M, 1>&)>& f,
                                            const Eigen::Matrix<double, M, 1>& x, double h = 1e-6) {
  Eigen::Matrix<double, K, M> J;
  for (int j = 0; j < M; ++j) {
    Eigen::Matrix<double, M, 1> a = x, b = x;
    a[j] += h;
    b[j] -= h;
    J.col(j) = (f(a) - f(b)) / (2 * h);
  }
  return J;
}

}  // namespace maploc::vo::test
