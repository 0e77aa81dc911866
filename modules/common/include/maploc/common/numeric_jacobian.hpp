#pragma once
// Central-difference Jacobians, the reference every analytic Jacobian of the project is tested
// against. Truncation error O(h^2 |f'''|), round-off O(eps |f| / h): with h = 1e-6 about 1e-10
// relative, so tests compare to ~1e-6 of the Jacobian's scale.
#include <functional>

#include <Eigen/Core>

#include "maploc/common/se2.hpp"

namespace maploc {

/// Central-difference Jacobian of f: R^M -> R^K at x (step h). When angle_row >= 0 that output
/// is an angle and its differences are wrapped to (-pi, pi] before dividing by 2h.
template <int K, int M>
Eigen::Matrix<double, K, M> NumericJacobian(
    const std::function<Eigen::Matrix<double, K, 1>(const Eigen::Matrix<double, M, 1>&)>& f,
    const Eigen::Matrix<double, M, 1>& x, double h = 1e-6, int angle_row = -1) {
  const Eigen::Matrix<double, K, 1> f0 = f(x);
  Eigen::Matrix<double, K, M> J(f0.size(), x.size());
  for (int j = 0; j < x.size(); ++j) {
    Eigen::Matrix<double, M, 1> a = x, b = x;
    a[j] += h;
    b[j] -= h;
    Eigen::Matrix<double, K, 1> d = f(a) - f(b);
    if (angle_row >= 0) d[angle_row] = WrapAngle(d[angle_row]);
    J.col(j) = d / (2 * h);
  }
  return J;
}

/// The same for dynamically sized functions (deduced from a lambda without template arguments).
inline Eigen::MatrixXd NumericJacobian(const std::function<Eigen::VectorXd(const Eigen::VectorXd&)>& f,
                                       const Eigen::VectorXd& x, double h = 1e-6, int angle_row = -1) {
  return NumericJacobian<Eigen::Dynamic, Eigen::Dynamic>(f, x, h, angle_row);
}

}  // namespace maploc
