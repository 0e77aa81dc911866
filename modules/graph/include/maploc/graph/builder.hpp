#pragma once
// Online graph construction of paper B's back end (§III.D-E, algorithms.md §4 "Back-end graph
// maintenance"): keyframes when the vehicle moved 0.2 m or turned 20 deg, odometry edges with
// the covariance propagated between keyframes (eq. 9), landmark tracks as pose-landmark edges
// (eq. 10), the filter's global pose as a gated prior on the keyframe (eq. 11), landmarks
// associated with sparse map features as robust global constraints or fixed nodes (eq. 12);
// optimised within a time budget, warm-started from the previous solution.
//
// Pure core: plain inputs in, plain outputs out; no LCM, no clock, no threads. After
// Configure(), the per-message methods never throw: problems are counted in Counters.
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "maploc/common/map_feature.hpp"
#include "maploc/common/odometry.hpp"
#include "maploc/common/params.hpp"
#include "maploc/common/se2.hpp"
#include "maploc/graph/graph.hpp"
#include "maploc/graph/solver.hpp"

namespace maploc::graph {

/// The solver as the builder runs it: at most 10 iterations in 60 ms per Optimize() (each
/// solve is warm-started from the previous one, so a few iterations suffice); the other options
/// are SolverOptions' defaults.
inline SolverOptions OnlineSolverOptions() {
  SolverOptions o;
  o.max_iterations = 10;
  o.max_solve_ms = 60.0;
  return o;
}

struct BuilderParams {
  /// Paper B Fig. 4: keyframes and landmarks are added from the first VO frame on (graph in the
  /// odometry frame, gauge on the first pose); the first valid global pose moves the whole graph
  /// rigidly into the map frame. Off: the graph starts at the first valid global pose.
  bool start_without_global_pose = true;
  double keyframe_distance_m = 0.2;       // new keyframe after this much translation [m] (paper B)
  double keyframe_angle_rad = 20.0 * M_PI / 180.0;  // ... or this much rotation [rad] (paper B)
  double min_odom_sigma_xy_m = 0.005;     // floor of the propagated odometry std per step [m]
  double min_odom_sigma_theta_rad = 0.001;  // ... [rad]
  // Slowly varying VO bias (algorithms.md §4; the scenario's VO: Ornstein-Uhlenbeck scale error
  // and heading-rate bias over distance, maploc/sim/scenario.hpp). A white per-step covariance
  // makes the graph over-trust VO over long spans, so each step of length l gets the extra
  // variance q l, with q = OuIntegratedVariance(sigma, corr, L*) / L*: the accumulated variance
  // of a chain of steps then equals that of the integrated bias at span L* (and bounds it from
  // above for shorter spans). 0 std: white model only.
  double odom_scale_bias_std = 0.0;       // stationary std of the relative scale error [-]
  double odom_scale_bias_corr_m = 150.0;  // its correlation length [m]
  double odom_heading_bias_std_rad_per_m = 0.0;  // stationary std of the heading-rate bias [rad/m]
  double odom_heading_bias_corr_m = 100.0;       // its correlation length [m]
  double odom_bias_match_m = 0.0;         // L*: span where the variances match [m]; 0: each
                                          // correlation length
  double lost_odom_sigma_xy_m = 1.0;      // std of a step whose VO was lost [m]
  double lost_odom_sigma_theta_rad = 0.2; // ... [rad]
  double prior_cov_inflation = 3.0;       // MCL covariance x this: correlated priors (algorithms.md §4)
  // The filter's estimates are correlated in time (its error is VO drift between corrections):
  // a prior at most every prior_interval_s, its covariance also x (1 + rho) / (1 - rho) with
  // rho = exp(-dt / prior_correlation_s), dt the time since the previous prior: the variance of
  // the mean of an AR(1) sequence is sigma^2 / N (1 + rho) / (1 - rho), so N such priors carry
  // the information the correlated sequence really has. 0: independent priors.
  double prior_interval_s = 0.0;          // minimum time between two priors [s]; 0: every keyframe
  double prior_correlation_s = 0.0;       // correlation time of the filter's error [s]; 0: white
  double prior_gate_chi2 = 16.27;         // chi2(3, 0.999): Mahalanobis gate of an MCL prior [-]
  int prior_max_consecutive_gated = 10;   // after this many gated priors in a row the graph restarts
                                          // on the filter (it relocalised) [-]
  /// No restart on the filter while the graph is anchored by the map itself: a landmark matched
  /// to a map feature (eq. 12) was observed within this many keyframes. The disagreement is then
  /// the filter's (its priors stay gated); 0: restart regardless (the filter is trusted more).
  int reset_anchor_keyframes = 0;
  double prior_dcs_phi = 1.0;             // DCS kernel on priors (multi-modal MCL) [-]
  double max_time_offset_s = 0.06;        // MCL / tracks must match a VO frame within this [s]
  double landmark_min_sigma_m = 0.05;     // floor of a landmark observation's std [m]
  double landmark_cauchy_delta = 2.45;    // sqrt(chi2(2, 0.95)) kernel on pose-landmark edges [-]
  double feature_gate_chi2 = 9.21;        // chi2(2, 0.99) landmark-to-map-feature gate (paper B) [-]
  double feature_search_radius_m = 5.0;   // nearest map feature within this [m]
  double feature_assoc_sigma_m = 0.5;     // Sigma_assoc added to the feature covariance [m]
  double feature_dcs_phi = 1.0;           // DCS kernel on feature constraints (wrong matches) [-]
  int feature_min_observations = 10;      // keyframes that saw a landmark before it is matched [-]
  /// One-to-one association holds among landmarks seen within this many keyframes of each other:
  /// a feature matched by a landmark last seen longer ago is free again (a revisit: the tracker
  /// starts a new track on the same object), and such old landmarks do not crowd a gate.
  /// 0: a feature is matched at most once for the whole drive.
  int feature_reuse_keyframes = 50;
  bool fix_landmarks_with_known_feature = true;  // paper B: fixed node when Sigma_f is known
  int window_keyframes = 400;             // poses older than this many keyframes are fixed (and the
                                          // landmarks only they saw); 0: never
  bool compute_covariances = true;        // marginals of the newest pose and the landmarks
  int odom_history = 512;                 // VO frames kept for time lookups [-]
  /// The solver of each Optimize(); its max_solve_ms is the time budget (must be > 0 here) and
  /// max_iterations the iteration limit per Optimize().
  SolverOptions solver = OnlineSolverOptions();

  template <typename A>
  void Serialize(A* a) {
    using namespace params;
    a->Visit("start_without_global_pose", &start_without_global_pose, "-",
             "build the graph in the odometry frame before the first global pose (paper B Fig. 4)");
    a->Visit("keyframe_distance_m", &keyframe_distance_m, "m", "new keyframe after this much translation", Positive());
    a->Visit("keyframe_angle_rad", &keyframe_angle_rad, "rad", "... or this much rotation", Positive());
    a->Visit("min_odom_sigma_xy_m", &min_odom_sigma_xy_m, "m", "floor of the odometry std per step", Positive());
    a->Visit("min_odom_sigma_theta_rad", &min_odom_sigma_theta_rad, "rad", "floor of the odometry heading std per step",
             Positive());
    a->Visit("odom_scale_bias_std", &odom_scale_bias_std, "-", "stationary std of the VO scale error (0: white model)",
             NonNegative());
    a->Visit("odom_scale_bias_corr_m", &odom_scale_bias_corr_m, "m", "correlation length of the scale error", Positive());
    a->Visit("odom_heading_bias_std_rad_per_m", &odom_heading_bias_std_rad_per_m, "rad/m",
             "stationary std of the VO heading-rate bias (0: white model)", NonNegative());
    a->Visit("odom_heading_bias_corr_m", &odom_heading_bias_corr_m, "m", "correlation length of the heading-rate bias",
             Positive());
    a->Visit("odom_bias_match_m", &odom_bias_match_m, "m",
             "span where the bias and chained-step variances match (0: each correlation length)", NonNegative());
    a->Visit("lost_odom_sigma_xy_m", &lost_odom_sigma_xy_m, "m", "std of a step whose VO was lost", Positive());
    a->Visit("lost_odom_sigma_theta_rad", &lost_odom_sigma_theta_rad, "rad", "heading std of a step whose VO was lost",
             Positive());
    a->Visit("prior_cov_inflation", &prior_cov_inflation, "-", "MCL covariance times this (correlated priors)",
             AtLeast(1.0));
    a->Visit("prior_interval_s", &prior_interval_s, "s", "minimum time between two priors (0: every keyframe)",
             NonNegative());
    a->Visit("prior_correlation_s", &prior_correlation_s, "s",
             "correlation time of the filter's error, inflates each prior (0: white)", NonNegative());
    a->Visit("prior_gate_chi2", &prior_gate_chi2, "-", "Mahalanobis gate of an MCL prior (chi2(3, 0.999))", Positive());
    a->Visit("prior_max_consecutive_gated", &prior_max_consecutive_gated, "-",
             "gated priors in a row before the graph restarts on the filter", NonNegative());
    a->Visit("reset_anchor_keyframes", &reset_anchor_keyframes, "-",
             "no restart while a map-matched landmark was seen within this many keyframes (0: restart regardless)",
             NonNegative());
    a->Visit("prior_dcs_phi", &prior_dcs_phi, "-", "DCS kernel on priors (multi-modal MCL)", Positive());
    a->Visit("max_time_offset_s", &max_time_offset_s, "s", "MCL / tracks must match a VO frame within this",
             NonNegative());
    a->Visit("landmark_min_sigma_m", &landmark_min_sigma_m, "m", "floor of a landmark observation's std", Positive());
    a->Visit("landmark_cauchy_delta", &landmark_cauchy_delta, "-", "Cauchy kernel on pose-landmark edges", Positive());
    a->Visit("feature_gate_chi2", &feature_gate_chi2, "-", "landmark-to-map-feature gate (chi2(2, 0.99), paper B)",
             Positive());
    a->Visit("feature_search_radius_m", &feature_search_radius_m, "m", "nearest map feature within this", Positive());
    a->Visit("feature_assoc_sigma_m", &feature_assoc_sigma_m, "m", "Sigma_assoc added to the feature covariance",
             NonNegative());
    a->Visit("feature_dcs_phi", &feature_dcs_phi, "-", "DCS kernel on feature constraints (wrong matches)", Positive());
    a->Visit("feature_min_observations", &feature_min_observations, "-",
             "keyframes that saw a landmark before it is matched", AtLeast(1));
    a->Visit("feature_reuse_keyframes", &feature_reuse_keyframes, "-",
             "a feature matched by a landmark last seen longer ago is free again (0: matched once)", NonNegative());
    a->Visit("fix_landmarks_with_known_feature", &fix_landmarks_with_known_feature, "-",
             "a landmark matched to a surveyed feature becomes a fixed node (paper B)");
    a->Visit("window_keyframes", &window_keyframes, "-", "poses older than this many keyframes are fixed (0: never)",
             NonNegative());
    a->Visit("compute_covariances", &compute_covariances, "-", "marginals of the newest pose and the landmarks");
    a->Visit("odom_history", &odom_history, "-", "VO frames kept for time lookups", AtLeast(2));
    a->VisitStruct("solver", &solver, "the solver of each Optimize(): max_solve_ms is its time budget");
  }

  /// Ranges (Serialize) and the cross-field conditions; on failure a one-line reason naming the field.
  bool Validate(std::string* why) const;
};

/// Variance of the integral over a span L of a stationary Ornstein-Uhlenbeck process with std
/// sigma and correlation length corr: 2 sigma^2 corr^2 (L / corr - 1 + exp(-L / corr)).
/// (sigma^2 L^2 for L << corr, 2 sigma^2 corr L for L >> corr.)
double OuIntegratedVariance(double sigma, double corr, double span);

/// The extra covariance of one odometry step (dx, dy, dtheta) from the bias model of the params:
/// q_s / l d d^T on the translation (a scale error is along the motion) and q_w l on the
/// heading, l = |d|.
Eigen::Matrix3d OdometryBiasCovariance(const SE2& step, const BuilderParams& params);

/// Inflation of a prior's covariance for an AR(1)-correlated sequence: (1 + rho) / (1 - rho),
/// rho = exp(-dt / tau); 1 when tau <= 0.
double CorrelatedPriorInflation(double dt_s, double tau_s);

/// The filter's global estimate (POSE_MCL).
struct GlobalPoseInput {
  int64_t utime = 0;
  SE2 T_map_body;
  Eigen::Matrix3d cov;
  bool valid = false;         // state OK and unimodal enough to be used
};

struct TrackObservation {
  int32_t track_id = 0;
  Eigen::Vector2d p_odom;     // track estimate in the odometry frame [m]
  Eigen::Matrix2d cov;        // its covariance [m^2]
  bool observed = false;      // associated with a detection in this scan
  int8_t class_id = 0;
};

/// LANDMARK_TRACKS.
struct TracksInput {
  int64_t utime = 0;
  std::vector<TrackObservation> tracks;
};

/// Sparse map features the landmarks are matched against (the map module provides them; the
/// type is common's MapFeature: id, p_map, cov_m2, cov_known = surveyed, the node is fixed on it).
class FeatureMap {
 public:
  virtual ~FeatureMap() = default;
  /// Features within radius of p_map, nearest first.
  virtual std::vector<MapFeature> Near(const Eigen::Vector2d& p_map, double radius_m) const = 0;
};

/// An in-memory feature map over common's kd-tree (FeatureIndex).
class PointFeatureMap : public FeatureMap {
 public:
  explicit PointFeatureMap(std::vector<MapFeature> features) : index_(std::move(features)) {}
  std::vector<MapFeature> Near(const Eigen::Vector2d& p_map, double radius_m) const override;

 private:
  FeatureIndex index_;
};

struct SmoothedPose {
  int64_t utime = 0;          // of the newest VO frame
  SE2 T_map_body;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  bool valid = false;
};

struct LandmarkEstimate {
  int32_t track_id = 0;
  int32_t feature_id = -1;    // associated map feature, -1 when none
  Eigen::Vector2d p_map;
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  int8_t class_id = 0;
  bool fixed = false;
};

struct BuilderCounters {
  int64_t odometry = 0, keyframes = 0, lost_odometry = 0;
  int64_t priors_added = 0, priors_gated = 0, priors_unmatched_time = 0, priors_invalid = 0;
  int64_t priors_subsampled = 0;  // skipped by prior_interval_s
  int64_t tracks_msgs = 0, landmark_edges = 0, landmarks = 0, tracks_unmatched_time = 0;
  int64_t feature_constraints = 0, landmarks_fixed = 0;
  int64_t optimizations = 0, solver_failures = 0, time_budget_hits = 0, covariance_failures = 0;
  int64_t bad_input = 0;      // non-finite or non-PD covariance values
  int64_t resets = 0;         // graph restarted on a persistently disagreeing (relocalised) filter
  int64_t resets_refused = 0; // ... not restarted because map features anchored the graph
};

class GraphBuilder {
 public:
  /// Throws maploc::Error when the parameters are invalid. The feature map may be null.
  explicit GraphBuilder(const BuilderParams& params, std::shared_ptr<const FeatureMap> features = nullptr);

  void AddOdometry(const OdometryIncrement& in);
  void AddGlobalPose(const GlobalPoseInput& in);
  void AddTracks(const TracksInput& in);

  /// Optimises within the budget; returns the solver summary (termination kNoVariables before
  /// the first keyframe).
  Summary Optimize();

  SmoothedPose Smoothed() const;
  const std::vector<LandmarkEstimate>& Landmarks() const { return landmarks_out_; }
  const BuilderCounters& counters() const { return counters_; }
  const Graph& graph() const { return graph_; }
  bool started() const { return started_; }
  /// In the map frame (a global pose has been used); outputs are valid only then.
  bool aligned() const { return aligned_; }

 private:
  struct Keyframe {
    int64_t utime = 0;
    int64_t pose_id = 0;
    SE2 T_odom_body;
    int prior_edge = -1;
    int64_t prev_prior_utime = -1;  // capture time of the prior before this keyframe's one
  };
  struct LandmarkState {
    int64_t var_id = 0;
    int32_t feature_id = -1;
    int8_t class_id = 0;
    int feature_edge = -1;
    int observations = 0;
    int last_keyframe = 0;     // index of the newest keyframe that observed it
    bool window_fixed = false; // fixed because every pose that saw it left the window
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();  // last marginal
  };
  struct PendingTrack {
    TrackObservation obs;
    int64_t utime = 0;
  };
  struct FeatureCandidate {
    double d2;
    int32_t track_id;
    MapFeature feature;
  };

  bool OdomAt(int64_t utime, SE2* T_odom_body) const;
  void AddKeyframe(const OdometryIncrement& in);
  void AddLandmarkEdges(const Keyframe& kf);
  void AssociateFeatures();
  /// Seen within feature_reuse_keyframes of the newest keyframe (holds its feature, crowds gates).
  bool RecentLandmark(const LandmarkState& st, int newest) const;
  /// The nearest free feature in the gate of landmark l (covariance cov) into *best; false
  /// unless exactly one feature is inside the gate.
  bool BestFeatureInGate(const Eigen::Vector2d& l, const Eigen::Matrix2d& cov, const std::vector<int32_t>& used,
                         const std::vector<int32_t>& used_before, FeatureCandidate* best) const;
  /// Another recent landmark inside feature f's gate.
  bool FeatureCrowded(int32_t track_id, const MapFeature& f, const Eigen::Matrix2d& cov, int newest) const;
  /// Eq. 12: the landmark fixed on a surveyed feature, else a robust prior towards it.
  void AnchorOnFeature(LandmarkState* st, const MapFeature& f);
  void StartAtGlobalPose(const GlobalPoseInput& in, const SE2& T_odom_mcl, const Eigen::Matrix3d& cov,
                         const RobustKernel& kernel);
  void ResetGraph();
  void UpdateOutputs();

  BuilderParams params_;
  std::shared_ptr<const FeatureMap> features_;
  Graph graph_;
  Solver solver_;
  BuilderCounters counters_;

  bool started_ = false;           // the graph has its first keyframe
  bool aligned_ = false;           // ... and is in the map frame
  std::deque<std::pair<int64_t, SE2>> odom_history_;
  std::vector<Keyframe> keyframes_;
  SE2 T_kf_cur_;                   // motion since the last keyframe
  Eigen::Matrix3d cov_kf_cur_ = Eigen::Matrix3d::Zero();
  int64_t last_utime_ = 0;
  SE2 last_T_odom_body_;
  int consecutive_gated_ = 0;
  int64_t last_prior_utime_ = -1;  // capture time of the newest prior in the graph
  int last_anchor_keyframe_ = -1;  // newest keyframe that observed a landmark matched to a feature
  std::map<int32_t, PendingTrack> pending_tracks_;   // observed since the last keyframe
  std::map<int32_t, LandmarkState> landmark_of_track_;
  int fixed_until_ = 0;
  int64_t next_pose_id_ = 0;       // ids stay unique across resets
  int64_t next_landmark_id_ = 0;            // keyframes [0, fixed_until_) are fixed by the window

  SmoothedPose smoothed_;
  std::vector<LandmarkEstimate> landmarks_out_;
};

}  // namespace maploc::graph
