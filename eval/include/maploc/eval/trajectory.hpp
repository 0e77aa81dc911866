#pragma once
// Trajectory evaluation and files: end-point drift, KITTI devkit-style segment errors (Geiger et
// al., CVPR 2012: translation % and rotation deg/m over sub-sequences of 100..800 m), and the
// KITTI (3x4 row-major per line) and TUM (t x y z qx qy qz qw) formats.
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "maploc/common/kitti.hpp"

namespace maploc::vo {

using Trajectory = std::vector<Eigen::Isometry3d>;  // T_world_cam per frame

Eigen::Isometry3d FromKittiPose(const kitti::Pose34& p);
/// Cumulative path length along the positions [m].
std::vector<double> PathLength(const Trajectory& t);

struct DriftReport {
  double path_length_m = 0.0;  // of the ground truth
  double end_error_m = 0.0;    // |p_est(end) - p_gt(end)|
  double drift_pct = 0.0;      // end_error_m / path_length_m * 100
  double end_rotation_deg = 0.0;  // angle of R_est(end)^T R_gt(end)
  // Error at the first frame past every 10 m of ground-truth path: (distance [m], error [%]).
  std::vector<std::pair<double, double>> per_10m;
};
/// est and gt must have the same length (>= 2) and share the first frame.
DriftReport EvaluateDrift(const Trajectory& est, const Trajectory& gt);

struct SegmentErrors {
  int segments = 0;          // evaluated (first frame, length) pairs; 0 when the run is too short
  double t_rel_pct = 0.0;    // mean translational error [%]
  double r_rel_deg_per_m = 0.0;
};
/// KITTI odometry metric: every 10th frame as start, lengths 100, 200, ..., 800 m.
SegmentErrors KittiSegmentErrors(const Trajectory& est, const Trajectory& gt);

/// Throws maploc::Error when the file cannot be written.
void WriteKittiTrajectory(const std::string& path, const Trajectory& t);
void WriteTumTrajectory(const std::string& path, const std::vector<double>& times_s, const Trajectory& t);

}  // namespace maploc::vo
