#pragma once
// landmark_obs_t -> tracker Detection, shared by the landmarks node and `maploc landmarks eval`
// so both feed the tracker the same values (VO_DELTA: maploc::OdometryFromMsg).
#include "maploc/landmark_obs_t.hpp"
#include "maploc/landmarks/tracker.hpp"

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

}  // namespace maploc::landmarks
