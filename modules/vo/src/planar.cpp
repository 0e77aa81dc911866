#include "maploc/vo/planar.hpp"

#include <cmath>

namespace maploc::vo {

Eigen::Matrix3d CameraToBody() {
  Eigen::Matrix3d C;
  C << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return C;
}

Eigen::Vector3d PlanarVector(const Eigen::Isometry3d& T) {
  const Eigen::Matrix3d C = CameraToBody();
  const Eigen::Vector3d t_b = C * T.translation();
  const Eigen::Matrix3d R_b = C * T.linear() * C.transpose();
  return {t_b.x(), t_b.y(), std::atan2(R_b(1, 0), R_b(0, 0))};
}

Eigen::Matrix<double, 3, 6> ToPlanarJacobian(const Eigen::Isometry3d& T) {
  const Eigen::Matrix3d C = CameraToBody();
  Eigen::Matrix<double, 3, 6> J = Eigen::Matrix<double, 3, 6>::Zero();
  // Translation: (dx, dy) = first two rows of C t.
  J.block<2, 3>(0, 0) = C.topRows<2>();
  // Rotation: R_b(r) = C R Exp(r) C^T, dR_b/dr_k = C R [e_k]x C^T; yaw = atan2(R10, R00).
  const Eigen::Matrix3d R_b = C * T.linear() * C.transpose();
  const double n2 = R_b(0, 0) * R_b(0, 0) + R_b(1, 0) * R_b(1, 0);
  for (int k = 0; k < 3; ++k) {
    const Eigen::Matrix3d dR = C * T.linear() * Skew(Eigen::Vector3d::Unit(k)) * C.transpose();
    J(2, 3 + k) = (R_b(0, 0) * dR(1, 0) - R_b(1, 0) * dR(0, 0)) / n2;
  }
  return J;
}

PlanarDelta ToPlanar(const Eigen::Isometry3d& T, const Matrix6d& cov) {
  PlanarDelta d;
  d.delta = SE2::FromVector(PlanarVector(T));
  const auto J = ToPlanarJacobian(T);
  d.covariance = J * cov * J.transpose();
  return d;
}

void PlanarIntegrator::Add(const PlanarDelta& d) {
  Eigen::Matrix3d A, B;
  ComposeJacobians(pose_, d.delta, &A, &B);
  cov_ = A * cov_ * A.transpose() + B * d.covariance * B.transpose();
  pose_ = pose_ * d.delta;
  distance_m_ += std::hypot(d.delta.x, d.delta.y);
}

}  // namespace maploc::vo
