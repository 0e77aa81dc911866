#pragma once
// Measurement model of the Path-Map MCL (paper B, Burger et al. IROS 2019, Sec. III-C.2):
//   p(z_t | x_t, M) = p(z_t | x_t, m) * p(m | T_t)
// with
//   - p(m | x_t): eq. 7, Gaussian in the Mahalanobis distance between the particle pose and the
//     Path-Map pose, orientation in degrees and the position-orientation cross terms zeroed so
//     that heading counts as strongly as metres;
//   - p(m | T_t): eq. 8, the product over the particle's past trajectory poses of Gaussians in
//     the perpendicular distance to the heading-aware nearest path segment, each raised to the
//     exponential distance weight alpha_k = exp(-delta_k / L);
//   - p(z_t | x_t, m): landmarks, Gaussian in the Mahalanobis distance to the nearest map
//     feature times the dimension-check weight omega (1 or 0.5), greedy one-to-one association
//     limited to the number of features owned by the Path-Map node.
// All functions here are pure (no state, no allocation when the scratch is reserved) and return
// log-likelihoods up to a constant that is the same for every particle.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "maploc/common/se2.hpp"
#include "maploc/mcl/pathmap/path_map.hpp"

namespace maploc::pathmap {

struct MeasurementParams {
  // eq. 7 (node pose). The Path-Map pose uncertainty is added to the cloud covariance P_t so
  // the Mahalanobis distance stays finite when the cloud collapses.
  double node_sigma_xy_m = 1.5;        // Path-Map position std [m]
  double node_sigma_heading_deg = 5.0;  // Path-Map heading std [deg]
  double heading_truncation_deg = 45.0;  // heading error clamp of eq. 7 [deg] (robustness)
  // eq. 8 (trajectory matching)
  double path_sigma_m = 1.5;           // sigma_pm of the perpendicular distance [m]
  double distance_truncation_m = 10.0;  // distances clamped here; no segment in range counts as this [m]
  double decay_length_m = 30.0;        // L in alpha_k = exp(-delta_k / L) [m]
  // landmarks
  double gate_chi2 = 9.21;               // chi2(2, 0.99): association gate on D^2 [-]
  int knn = 2;                            // map features considered per landmark (kd-tree) [-]
  double dimension_mismatch_weight = 0.5;  // omega when class or size disagree (paper B) [-]
  double width_tolerance_m = 0.3;         // |width_obs - width_map| accepted below max(this, rel * width_map) [m]
  double width_tolerance_rel = 0.5;       // [-]

  template <typename A>
  void Serialize(A* a) {
    using namespace params;
    a->Visit("node_sigma_xy_m", &node_sigma_xy_m, "m", "eq. 7: Path-Map position std", Positive());
    a->Visit("node_sigma_heading_deg", &node_sigma_heading_deg, "deg", "eq. 7: Path-Map heading std", Positive());
    a->Visit("heading_truncation_deg", &heading_truncation_deg, "deg", "eq. 7: heading error clamp",
             Range{0.0, 180.0, true, false});
    a->Visit("path_sigma_m", &path_sigma_m, "m", "eq. 8: sigma_pm of the perpendicular distance", Positive());
    a->Visit("distance_truncation_m", &distance_truncation_m, "m", "eq. 8: distances clamped here", Positive());
    a->Visit("decay_length_m", &decay_length_m, "m", "eq. 8: L in alpha_k = exp(-delta_k / L)", Positive());
    a->Visit("gate_chi2", &gate_chi2, "-", "landmark association gate on D^2", Positive());
    a->Visit("knn", &knn, "-", "map features considered per landmark", Between(1, 16));
    a->Visit("dimension_mismatch_weight", &dimension_mismatch_weight, "-", "omega when class or size disagree",
             Range{0.0, 1.0, true, false});
    a->Visit("width_tolerance_m", &width_tolerance_m, "m", "width accepted below max(this, rel * width_map)", NonNegative());
    a->Visit("width_tolerance_rel", &width_tolerance_rel, "-", "relative width tolerance", NonNegative());
  }
  bool Validate(std::string* error) const;
  /// Log-likelihood of an unassociated landmark: the likelihood at the gate, so that an
  /// association is taken only when it explains the landmark better than "no feature" and the
  /// likelihood is continuous in the particle pose.
  double LogMiss() const { return -0.5 * gate_chi2; }
};

// ---- eq. 7 ------------------------------------------------------------------------------------

/// Information matrix of eq. 7 in (x [m], y [m], theta [deg]) built once per update from the
/// cloud covariance (x, y, theta [rad]); also the cost bound used for poses with no segment.
struct NodePoseModel {
  Eigen::Matrix3d information = Eigen::Matrix3d::Identity();  // [1/m^2, 1/deg^2]
  double max_cost = 0.0;  // cost of a pose with no segment in range [-]
};
NodePoseModel MakeNodePoseModel(const Eigen::Matrix3d& cloud_cov_rad, const MeasurementParams& params);

/// log p(m | x) of eq. 7 for the particle pose x and its matched Path-Map pose (foot point on
/// the heading-aware nearest segment, heading of that segment). Position error clamped to
/// distance_truncation_m, heading error to heading_truncation_deg.
double NodePoseLogLikelihood(const SE2& x, const PathMatch& match, const NodePoseModel& model,
                             const MeasurementParams& params);

// ---- eq. 8 ------------------------------------------------------------------------------------

/// Sum over k of alpha_k * min(d_k, d_max)^2 for the trajectory poses x * T_cur_k (T_cur_k: pose
/// k in the frame of the current pose, from odometry); log p(m | T) = -sum / (2 sigma_pm^2).
double TrajectorySquaredDistanceSum(const SE2& x, const SE2* T_cur_k, const double* alpha, size_t n,
                                    const PathMapIndex& map, const MeasurementParams& params);

// ---- landmarks --------------------------------------------------------------------------------

struct LandmarkObs {
  double x_body_m = 0.0;  // vehicle frame, forward [m]
  double y_body_m = 0.0;  // vehicle frame, left [m]
  Eigen::Matrix2d cov_body = Eigen::Matrix2d::Identity();  // [m^2]
  int8_t class_id = 0;    // landmark_obs_t.CLASS_* (0 = unknown)
  double width_m = -1.0;  // estimated dimension [m], <= 0 unknown
};

/// Dimension-check weight omega of paper B: 1 when class and width agree (or are unknown),
/// dimension_mismatch_weight otherwise.
double DimensionWeight(const LandmarkObs& obs, const MapFeature& feature, const MeasurementParams& params);

struct Association {
  int32_t landmark = -1;
  int32_t feature = -1;
  double d2 = 0.0;          // squared Mahalanobis distance [-]
  double log_weight = 0.0;  // log(omega) - d2 / 2
};

/// Reusable buffers so the per-particle call does not allocate.
struct LandmarkScratch {
  std::vector<Association> candidates;
  std::vector<uint8_t> landmark_used;
  std::vector<int32_t> features_used;
  void Reserve(size_t num_landmarks, int knn);
};

/// log p(z | x, m) = sum_assoc (log omega_i - D_i^2 / 2) + n_unassoc * LogMiss(). Candidates are
/// the knn nearest map features of each landmark mapped with x; pairs inside the gate that beat
/// LogMiss() are accepted greedily in descending likelihood, one-to-one, at most `limit` pairs
/// (the node's feature count). Writes the accepted pairs to `accepted` when not null.
double LandmarkLogLikelihood(const SE2& x, const LandmarkObs* landmarks, size_t n, int32_t limit,
                             const PathMapIndex& map, const MeasurementParams& params,
                             LandmarkScratch* scratch, size_t* num_associated,
                             std::vector<Association>* accepted = nullptr);

}  // namespace maploc::pathmap
