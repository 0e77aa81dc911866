#pragma once
// landmark_obs_t -> tracker Detection and vo_delta_t -> odometry sample, shared by the landmarks
// node and `maploc landmarks eval` so both feed the tracker the same values.
#include <cmath>

#include "maploc/landmark_obs_t.hpp"
#include "maploc/landmarks/odometry_buffer.hpp"
#include "maploc/landmarks/tracker.hpp"
#include "maploc/vo_delta_t.hpp"

namespace maploc::landmarks {

inline Detection DetectionFromObs(const landmark_obs_t& m, int i) {
  Detection d;
  d.x_body_m = m.x[i];
  d.y_body_m = m.y[i];
  d.cov_body << m.cov[i][0], m.cov[i][1], m.cov[i][1], m.cov[i][2];
  d.class_id = m.class_id[i];
  d.width_m = m.width[i];
  d.height_m = m.height[i];
  return d;
}

/// The increment, its covariance and the odometry-frame pose of a VO_DELTA (a non-finite heading
/// becomes NaN: the buffer then rejects the sample).
inline VoSample VoSampleFromMsg(const vo_delta_t& m) {
  VoSample s;
  s.utime = m.utime;
  s.prev_utime = m.prev_utime;
  s.lost = m.status == vo_delta_t::STATUS_LOST;
  s.delta = SE2(m.dx, m.dy, m.dheading);
  s.has_delta = true;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) s.cov_delta(r, c) = m.cov_planar[3 * r + c];
  s.T_odom_body = SE2(m.odom_x, m.odom_y, std::isfinite(m.odom_heading) ? m.odom_heading : NAN);
  return s;
}

}  // namespace maploc::landmarks
