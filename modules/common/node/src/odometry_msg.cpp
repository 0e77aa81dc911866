#include "maploc/common/odometry_msg.hpp"

#include <cmath>

namespace maploc {

OdometryIncrement OdometryFromMsg(const vo_delta_t& m) {
  OdometryIncrement o;
  o.utime = m.utime;
  o.prev_utime = m.prev_utime;
  o.seq = m.seq;
  o.status = static_cast<OdometryStatus>(m.status);
  o.kind = static_cast<OdometryKind>(m.kind);
  o.dx = m.dx;
  o.dy = m.dy;
  o.dheading = m.dheading;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) o.cov(r, c) = m.cov_planar[3 * r + c];
  o.ground_scale = m.ground_scale;
  o.T_odom_body = SE2(m.odom_x, m.odom_y, std::isfinite(m.odom_heading) ? m.odom_heading : NAN);
  return o;
}

}  // namespace maploc
