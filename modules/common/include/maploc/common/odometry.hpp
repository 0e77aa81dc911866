#pragma once
// The one planar odometry increment of the project: what the VO reports per frame (VO_DELTA),
// free of LCM, as mcl, landmarks and graph consume it. Vehicle frame: x forward, y left,
// heading counter-clockwise. The node library (maploc/common/odometry_msg.hpp) converts
// vo_delta_t into it; the cores only see this type.
#include <cstdint>

#include <Eigen/Core>

#include "maploc/common/se2.hpp"

namespace maploc {

/// Matches vo_delta_t.STATUS_*.
enum class OdometryStatus : int8_t { kOk = 0, kDegraded = 1, kLost = 2 };
/// Matches vo_delta_t.KIND_*. Mono: dx, dy are in VO units (unknown global scale).
enum class OdometryKind : int8_t { kStereo = 0, kMono = 1 };

struct OdometryIncrement {
  int64_t utime = 0;       // capture time of the current frame [us]
  int64_t prev_utime = 0;  // capture time of the previous frame [us]
  int32_t seq = 0;         // message sequence number (gaps: lost increments) [-]
  OdometryStatus status = OdometryStatus::kOk;
  OdometryKind kind = OdometryKind::kStereo;
  // The motion from prev_utime to utime exactly as measured (the heading is not re-wrapped, so
  // a consumer using the raw numbers sees the sensor's bits; T_prev_cur() gives the SE2).
  double dx = 0.0;        // forward motion [m] (stereo) or [VO unit] (mono)
  double dy = 0.0;        // leftward motion [m] or [VO unit]
  double dheading = 0.0;  // heading change, counter-clockwise [rad]
  /// Covariance of (dx, dy, dheading) [m^2 or unit^2, rad^2]. Zero: the consumer's own model.
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  double ground_scale = 0.0;  // mono: ground-plane scale estimate [m per VO unit], <= 0 if none
  SE2 T_odom_body;            // integrated pose in the odometry frame (starts at 0, 0, 0) [m, rad]

  /// The motion as an SE2 T_prev_cur (heading wrapped).
  SE2 T_prev_cur() const { return SE2(dx, dy, dheading); }
  /// Sets dx, dy, dheading from an SE2.
  void set_T_prev_cur(const SE2& T) {
    dx = T.x;
    dy = T.y;
    dheading = T.theta;
  }
  /// STATUS_LOST: the motion is meaningless (the integrated pose still holds).
  bool lost() const { return status == OdometryStatus::kLost; }
};

}  // namespace maploc
