#pragma once
// The output of one VO step: the relative motion of the camera, its uncertainty and its quality.
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace maploc::vo {

/// Same numbering as vo_delta_t.STATUS_*.
enum class Status : int8_t { kOk = 0, kDegraded = 1, kLost = 2 };
const char* StatusName(Status s);

struct Motion {
  int64_t utime = 0;       // capture time of the current frame [us]
  int64_t prev_utime = 0;  // capture time of the previous frame [us] (0 on the first frame)
  Status status = Status::kLost;
  const char* reason = "";  // why the status is not ok (static string; empty when ok)

  /// Pose of the current left camera in the previous left camera frame (KITTI camera axes:
  /// x right, y down, z forward). For monocular VO |t| = 1 (scale unknown) unless stated.
  /// When the status is lost this is the constant-velocity guess, not a measurement.
  Eigen::Isometry3d T_prev_cur = Eigen::Isometry3d::Identity();
  /// Covariance of (tx, ty, tz, rx, ry, rz), see the perturbation in stereo_pose.hpp [m^2, rad^2].
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();

  int features = 0;        // features with a valid 3-D point carried to the next frame
  int matches = 0;         // circular matches (prev stereo -> cur stereo) entering RANSAC
  int inliers = 0;         // matches consistent with the motion
  double reproj_rms_px = 0.0;  // RMS reprojection error of the inliers [px]
  double parallax_px = 0.0;    // median image motion of the matches [px]
  double ground_scale = 0.0;   // monocular only: metres per unit translation, <= 0 if none

  bool valid() const { return status != Status::kLost; }
};

}  // namespace maploc::vo
