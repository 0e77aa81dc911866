#pragma once
// Trajectories and their metrics: end-point drift and the KITTI odometry segment metric (Geiger
// et al., CVPR 2012, devkit `evaluate_odometry`: translation % and rotation deg/m over every
// sub-sequence of 100, 200, ..., 800 m that starts at every 10th frame).
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "maploc/common/kitti.hpp"
#include "maploc/common/se2.hpp"

namespace maploc::eval {

using Trajectory = std::vector<Eigen::Isometry3d>;  // T_world_cam per frame

Eigen::Isometry3d FromKittiPose(const kitti::Pose34& p);
/// A planar pose as a 3D one: (x, y) in the plane z = 0, theta about z.
Eigen::Isometry3d FromSE2(const SE2& p);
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
/// KITTI odometry metric: every 10th frame as start, lengths 100, 200, ..., 800 m of ground-truth
/// path; a segment ends at the first frame more than its length past its start (the devkit's
/// rule). est and gt have the same length.
SegmentErrors KittiSegmentErrors(const Trajectory& est, const Trajectory& gt);
/// The same metric on planar trajectories (the rotation error is then the heading error).
SegmentErrors KittiSegmentErrors(const std::vector<SE2>& est, const std::vector<SE2>& gt);

}  // namespace maploc::eval
