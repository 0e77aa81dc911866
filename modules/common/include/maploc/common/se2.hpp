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

}  // namespace maploc
