#pragma once
// The one SE(2) type of the project: a planar rigid transform T_a_b (pose of frame b in frame a).
#include <cmath>

#include <Eigen/Core>

namespace maploc {

/// Wraps an angle to (-pi, pi].
inline double WrapAngle(double a) {
  a = std::fmod(a + M_PI, 2.0 * M_PI);
  if (a <= 0.0) a += 2.0 * M_PI;
  return a - M_PI;
}

struct SE2 {
  double x = 0.0;      // [m]
  double y = 0.0;      // [m]
  double theta = 0.0;  // [rad], kept wrapped to (-pi, pi]

  SE2() = default;
  SE2(double x_, double y_, double theta_) : x(x_), y(y_), theta(WrapAngle(theta_)) {}

  /// T_a_c = T_a_b * T_b_c
  SE2 operator*(const SE2& o) const {
    const double c = std::cos(theta), s = std::sin(theta);
    return SE2(x + c * o.x - s * o.y, y + s * o.x + c * o.y, theta + o.theta);
  }
  SE2 Inverse() const {
    const double c = std::cos(theta), s = std::sin(theta);
    return SE2(-c * x - s * y, s * x - c * y, -theta);
  }
  /// Maps a point given in frame b into frame a.
  Eigen::Vector2d operator*(const Eigen::Vector2d& p) const {
    const double c = std::cos(theta), s = std::sin(theta);
    return {x + c * p.x() - s * p.y(), y + s * p.x() + c * p.y()};
  }
  Eigen::Vector2d translation() const { return {x, y}; }
  Eigen::Matrix2d rotation() const {
    const double c = std::cos(theta), s = std::sin(theta);
    Eigen::Matrix2d r;
    r << c, -s, s, c;
    return r;
  }
  Eigen::Vector3d vector() const { return {x, y, theta}; }
  static SE2 FromVector(const Eigen::Vector3d& v) { return SE2(v.x(), v.y(), v.z()); }
};

/// Relative transform T_a_b^{-1} T_a_c = T_b_c.
inline SE2 Between(const SE2& a, const SE2& b) { return a.Inverse() * b; }

// Jacobians of the group operations in the additive (x, y, theta) coordinates of SE2, the
// parametrisation the graph solver's x (+) dx, the covariance propagation of odometry
// (P' = J_first P J_first^T + J_second Q J_second^T, Smith-Self-Cheeseman) and the tracker use.
// A null Jacobian pointer is skipped. Checked against central differences in test/se2_test.cpp.

/// d(T_a_b * T_b_c)/d(T_a_b) and d(T_a_b * T_b_c)/d(T_b_c).
inline void ComposeJacobians(const SE2& T_a_b, const SE2& T_b_c, Eigen::Matrix3d* J_first,
                             Eigen::Matrix3d* J_second) {
  // x_c = x_b + c dx - s dy, y_c = y_b + s dx + c dy, theta_c = theta_b + dtheta.
  const double c = std::cos(T_a_b.theta), s = std::sin(T_a_b.theta);
  if (J_first != nullptr) {
    *J_first << 1, 0, -s * T_b_c.x - c * T_b_c.y,  //
        0, 1, c * T_b_c.x - s * T_b_c.y,           //
        0, 0, 1;
  }
  if (J_second != nullptr) {
    *J_second << c, -s, 0,  //
        s, c, 0,            //
        0, 0, 1;
  }
}

/// T_a_c = T_a_b * T_b_c with the Jacobians of ComposeJacobians.
inline SE2 Compose(const SE2& T_a_b, const SE2& T_b_c, Eigen::Matrix3d* J_first,
                   Eigen::Matrix3d* J_second) {
  ComposeJacobians(T_a_b, T_b_c, J_first, J_second);
  return T_a_b * T_b_c;
}

/// T_b_a = T_a_b^{-1} and d(T_b_a)/d(T_a_b).
inline SE2 Inverse(const SE2& T_a_b, Eigen::Matrix3d* J) {
  if (J != nullptr) {
    const double c = std::cos(T_a_b.theta), s = std::sin(T_a_b.theta);
    const double x = T_a_b.x, y = T_a_b.y;
    *J << -c, -s, s * x - c * y,  //
        s, -c, c * x + s * y,     //
        0, 0, -1;
  }
  return T_a_b.Inverse();
}

/// T_b_c = T_a_b^{-1} T_a_c and its Jacobians with respect to T_a_b and T_a_c.
inline SE2 Between(const SE2& T_a_b, const SE2& T_a_c, Eigen::Matrix3d* J_first,
                   Eigen::Matrix3d* J_second) {
  const double c = std::cos(T_a_b.theta), s = std::sin(T_a_b.theta);
  if (J_first != nullptr) {
    const double dx = T_a_c.x - T_a_b.x, dy = T_a_c.y - T_a_b.y;
    *J_first << -c, -s, -s * dx + c * dy,  //
        s, -c, -c * dx - s * dy,           //
        0, 0, -1;
  }
  if (J_second != nullptr) {
    *J_second << c, s, 0,  //
        -s, c, 0,          //
        0, 0, 1;
  }
  return Between(T_a_b, T_a_c);
}

}  // namespace maploc
