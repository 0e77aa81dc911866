#include "maploc/landmarks/motion.hpp"

#include <cmath>

namespace maploc::landmarks {

void Compound(const SE2& T_a_b, const Eigen::Matrix3d& cov_ab, const SE2& T_b_c,
              const Eigen::Matrix3d& cov_bc, SE2* T_a_c, Eigen::Matrix3d* cov_ac) {
  Eigen::Matrix3d J1, J2;
  ComposeJacobians(T_a_b, T_b_c, &J1, &J2);
  *T_a_c = T_a_b * T_b_c;
  Eigen::Matrix3d cov = J1 * cov_ab * J1.transpose() + J2 * cov_bc * J2.transpose();
  *cov_ac = 0.5 * (cov + cov.transpose());
}

Eigen::Matrix<double, 2, 3> DriftJacobian(const SE2& T_odom_prev, const SE2& T_odom_cur,
                                          const Eigen::Vector2d& p_odom) {
  const Eigen::Vector2d lever = p_odom - T_odom_cur.translation();
  Eigen::Matrix<double, 2, 3> G;
  G.leftCols<2>() = T_odom_prev.rotation();
  G(0, 2) = -lever.y();
  G(1, 2) = lever.x();
  return G;
}

Eigen::Vector2d DriftedPoint(const SE2& T_odom_prev, const SE2& T_prev_cur,
                             const Eigen::Vector2d& p_odom, const Eigen::Vector3d& e) {
  const SE2 T_prev_cur_true(T_prev_cur.x - e.x(), T_prev_cur.y - e.y(), T_prev_cur.theta - e.z());
  const SE2 T_odom_cur = T_odom_prev * T_prev_cur;
  // The landmark seen from the true current pose, placed at the estimated current pose.
  const Eigen::Vector2d p_cur_true = (T_odom_prev * T_prev_cur_true).Inverse() * p_odom;
  return T_odom_cur * p_cur_true;
}

}  // namespace maploc::landmarks
