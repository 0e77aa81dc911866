#include "maploc/graph/edges.hpp"

#include <cmath>

namespace maploc::graph {

Eigen::Vector3d OdometryError(const SE2& x_i, const SE2& x_j, const SE2& z, Eigen::Matrix3d* J_i,
                              Eigen::Matrix3d* J_j) {
  return OdometryError(x_i, x_j, z, std::cos(z.theta), std::sin(z.theta), J_i, J_j);
}

Eigen::Vector3d OdometryError(const SE2& x_i, const SE2& x_j, const SE2& z, double cz, double sz,
                              Eigen::Matrix3d* J_i, Eigen::Matrix3d* J_j) {
  const double ci = std::cos(x_i.theta), si = std::sin(x_i.theta);
  const double dx = x_j.x - x_i.x, dy = x_j.y - x_i.y;
  // q = R_i^T dt (pose j seen from pose i), then e_t = R_z^T (q - t_z).
  const double qx = ci * dx + si * dy, qy = -si * dx + ci * dy;
  const double ux = qx - z.x, uy = qy - z.y;
  Eigen::Vector3d e(cz * ux + sz * uy, -sz * ux + cz * uy,
                    WrapSmallAngle(x_j.theta - x_i.theta - z.theta));
  if (J_i != nullptr || J_j != nullptr) {
    // M = R_z^T R_i^T = R(theta_i + theta_z)^T.
    const double cm = ci * cz - si * sz, sm = si * cz + ci * sz;  // cos/sin(theta_i + theta_z)
    if (J_j != nullptr) {
      *J_j << cm, sm, 0.0,  //
          -sm, cm, 0.0,     //
          0.0, 0.0, 1.0;
    }
    if (J_i != nullptr) {
      // d e_t / d theta_i = R_z^T (dR_i^T/dtheta_i) dt, dR_i^T/dtheta = [[-s, c], [-c, -s]].
      const double px = -si * dx + ci * dy, py = -ci * dx - si * dy;
      *J_i << -cm, -sm, cz * px + sz * py,  //
          sm, -cm, -sz * px + cz * py,      //
          0.0, 0.0, -1.0;
    }
  }
  return e;
}

Eigen::Vector2d PoseLandmarkError(const SE2& x_i, const Eigen::Vector2d& l_j,
                                  const Eigen::Vector2d& z, Matrix23d* J_i, Eigen::Matrix2d* J_j) {
  const double c = std::cos(x_i.theta), s = std::sin(x_i.theta);
  const double dx = l_j.x() - x_i.x, dy = l_j.y() - x_i.y;
  const Eigen::Vector2d e(c * dx + s * dy - z.x(), -s * dx + c * dy - z.y());
  if (J_i != nullptr) {
    *J_i << -c, -s, -s * dx + c * dy,  //
        s, -c, -c * dx - s * dy;
  }
  if (J_j != nullptr) {
    *J_j << c, s,  //
        -s, c;
  }
  return e;
}

Eigen::Vector3d PosePriorError(const SE2& x_i, const SE2& z, Eigen::Matrix3d* J_i) {
  if (J_i != nullptr) J_i->setIdentity();
  return {x_i.x - z.x, x_i.y - z.y, WrapSmallAngle(x_i.theta - z.theta)};
}

Eigen::Vector2d PointPriorError(const Eigen::Vector2d& l_j, const Eigen::Vector2d& f,
                                Eigen::Matrix2d* J_j) {
  if (J_j != nullptr) J_j->setIdentity();
  return l_j - f;
}

}  // namespace maploc::graph
