#pragma once
// Path-Map Monte Carlo localization (paper B, Burger et al. IROS 2019, Sec. III-C): particles
// (x, y, theta) in the map frame, propagated by odometry, weighted by the Path-Map measurement
// model (measurement.hpp: eq. 7 node pose, eq. 8 trajectory matching, landmark likelihood),
// resampled low-variance when the effective sample size drops, initialized from a GNSS fix or
// uniformly along the Path-Map (Sec. III-C.3).
//
// The core is pure: no clock, thread, file or bus; Step() never throws and never allocates after
// Configure (buffers are sized from the parameters); problems are counted in PathMapCounters.
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "maploc/common/se2.hpp"
#include "maploc/mcl/pathmap/measurement.hpp"
#include "maploc/mcl/pathmap/path_map.hpp"

namespace maploc::pathmap {

struct PathMapMclParams {
  int num_particles = 2000;  // [-]
  uint64_t seed = 1;         // random generator seed (runs are reproducible) [-]

  // Motion model: per-step noise std = sqrt(input variance + (rate * distance)^2 + floor^2).
  bool use_input_covariance = true;     // add the odometry's own planar covariance
  double trans_noise_per_m = 0.03;      // translation noise per metre travelled [m/m]
  double heading_noise_deg_per_m = 0.3;  // heading noise per metre travelled [deg/m]
  double trans_noise_floor_m = 0.01;    // per step, also when standing [m]
  double heading_noise_floor_deg = 0.05;  // per step [deg]

  // Keyframes of the shared odometry trajectory (paper B: 0.2 m or 20 deg).
  double keyframe_distance_m = 0.2;  // [m]
  double keyframe_angle_deg = 20.0;  // [deg]

  // Weighting schedule and trajectory window of eq. 8.
  double update_distance_m = 1.0;    // path terms are applied after this much travel [m]
  double trajectory_length_m = 60.0;  // past trajectory used by eq. 8 [m]
  double trajectory_spacing_m = 2.0;  // spacing of the matched trajectory poses [m]
  /// Overlapping windows see the same poses again at every update. The eq. 8 log-likelihood is
  /// scaled by gain * (distance since the last update) / decay_length_m, so that a stretch of
  /// road contributes about `gain` times in total (sum over updates of alpha ~ L / spacing).
  double trajectory_evidence_gain = 1.0;  // [-]
  bool use_node_pose = true;   // eq. 7 term
  bool use_trajectory = true;  // eq. 8 product
  bool use_landmarks = true;   // landmark likelihood

  double resample_ess_fraction = 0.5;  // resample when ESS < fraction * N [-]

  // Dominant-mode estimate: weight histogram on (cell, heading quadrant), then the weighted
  // mean of the particles within mode_radius_m / mode_heading_deg of the best bin's mean.
  double mode_cell_m = 10.0;       // [m]
  double mode_radius_m = 10.0;     // [m]
  double mode_heading_deg = 45.0;  // [deg]

  // Initialization.
  double init_lateral_std_m = 2.0;     // uniform init: lateral spread about the path [m]
  double init_heading_std_deg = 5.0;   // heading spread about the path direction [deg]

  MeasurementParams measurement;

  template <typename A>
  void Serialize(A* a) {
    using namespace params;
    a->Visit("num_particles", &num_particles, "-", "particles", Between(1, 1e6));
    a->Visit("seed", &seed, "-", "random generator seed");
    a->Visit("use_input_covariance", &use_input_covariance, "-", "add the odometry's own planar covariance");
    a->Visit("trans_noise_per_m", &trans_noise_per_m, "m/m", "translation noise per metre travelled", NonNegative());
    a->Visit("heading_noise_deg_per_m", &heading_noise_deg_per_m, "deg/m", "heading noise per metre travelled", NonNegative());
    a->Visit("trans_noise_floor_m", &trans_noise_floor_m, "m", "translation noise per step", NonNegative());
    a->Visit("heading_noise_floor_deg", &heading_noise_floor_deg, "deg", "heading noise per step", NonNegative());
    a->Visit("keyframe_distance_m", &keyframe_distance_m, "m", "keyframe spacing of the odometry trajectory", Positive());
    a->Visit("keyframe_angle_deg", &keyframe_angle_deg, "deg", "keyframe on this much turn", Positive());
    a->Visit("update_distance_m", &update_distance_m, "m", "path terms applied after this much travel (>= keyframe_distance_m)");
    a->Visit("trajectory_length_m", &trajectory_length_m, "m", "past trajectory used by eq. 8", Between(0, 1000));
    a->Visit("trajectory_spacing_m", &trajectory_spacing_m, "m", "spacing of the matched poses (>= keyframe_distance_m)");
    a->Visit("trajectory_evidence_gain", &trajectory_evidence_gain, "-", "times a stretch of road counts in total", NonNegative());
    a->Visit("use_node_pose", &use_node_pose, "-", "eq. 7 term");
    a->Visit("use_trajectory", &use_trajectory, "-", "eq. 8 product");
    a->Visit("use_landmarks", &use_landmarks, "-", "landmark likelihood");
    a->Visit("resample_ess_fraction", &resample_ess_fraction, "-", "resample when ESS < fraction * N", Fraction());
    a->Visit("mode_cell_m", &mode_cell_m, "m", "cell of the mode histogram", Positive());
    a->Visit("mode_radius_m", &mode_radius_m, "m", "mode: particles within this of the best bin", Positive());
    a->Visit("mode_heading_deg", &mode_heading_deg, "deg", "mode: ... and within this heading", Positive());
    a->Visit("init_lateral_std_m", &init_lateral_std_m, "m", "uniform init: lateral spread about the path", NonNegative());
    a->Visit("init_heading_std_deg", &init_heading_std_deg, "deg", "heading spread about the path direction", NonNegative());
    a->VisitStruct("measurement", &measurement, "eqs. 7, 8 and the landmark likelihood");
  }
  bool Validate(std::string* error) const;
};

/// Odometry between two consecutive frames, in the vehicle frame of the previous one.
struct OdometryStep {
  SE2 delta;                               // T_prev_cur [m, rad]
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();  // covariance of (dx, dy, dtheta) [m^2, rad^2]
};

struct GnssPrior {
  double x = 0.0, y = 0.0;  // map frame [m]
  Eigen::Matrix2d cov = Eigen::Matrix2d::Identity();  // [m^2]
  bool has_heading = false;
  double heading_rad = 0.0;
  double heading_std_rad = 0.1;
};

enum class FilterState : int8_t { kNotInitialized = 0, kOk = 2 };

struct PathMapEstimate {
  bool valid = false;
  SE2 T_map_body;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();  // of the dominant mode (x, y, theta) [m^2, rad^2]
  double mode_weight = 0.0;   // weight fraction in the dominant mode [0, 1]
  double ess = 0.0;           // effective sample size [particles]
  double path_distance_m = -1.0;  // distance of the estimate to the Path-Map, -1 if none in range
  int num_associated = 0;     // landmarks associated at the last update (best particle)
};

struct PathMapCounters {
  int64_t steps = 0;
  int64_t updates = 0;            // weighting steps
  int64_t landmark_updates = 0;   // weighting steps that used landmarks
  int64_t resamples = 0;
  int64_t keyframes = 0;
  int64_t bad_odometry = 0;       // non-finite odometry steps (skipped)
  int64_t bad_covariance = 0;     // non-finite / negative odometry covariance (noise floor used)
  int64_t bad_landmarks = 0;      // non-finite landmark observations (skipped)
  int64_t bad_gnss = 0;           // rejected GNSS priors
  int64_t out_of_map = 0;         // steps whose estimate has no path segment within reach
  int64_t weight_collapse = 0;    // all log-weights non-finite: weights reset to uniform
  int64_t not_initialized = 0;    // steps before initialization
};

class PathMapMcl {
 public:
  /// Throws maploc::Error on invalid parameters or a null map.
  PathMapMcl(const PathMapMclParams& params, std::shared_ptr<const PathMapIndex> map);

  /// Gaussian around the fix (paper B, Sec. III-C.3). Heading from the prior when given, else
  /// the direction of the nearest Path-Map segment. Returns false (counted) for a bad prior.
  bool InitFromGnss(const GnssPrior& prior);
  /// Uniform along the Path-Map (paper B, Sec. III-C.3).
  void InitUniform();
  /// Robust position measurement (not in paper B; used for place matches): each weight is
  /// multiplied by exp(-d^2 / (2 sigma^2)) + exp(-gate_chi2 / 2), d the particle's distance to
  /// (x, y), so an aliased match far from the cloud changes nothing. Never throws; ignored
  /// (counted as bad_gnss) for non-finite input or before initialization.
  void ApplyPositionLikelihood(double x, double y, double sigma_m);
  /// Back to not initialized; the odometry trajectory and the counters are kept.
  void Reset() {
    state_ = FilterState::kNotInitialized;
    estimate_.valid = false;
  }

  /// One odometry step with the landmarks observed at its end (vehicle frame, may be empty).
  /// Never throws.
  const PathMapEstimate& Step(const OdometryStep& odometry, const LandmarkObs* landmarks, size_t num_landmarks);

  FilterState state() const { return state_; }
  const PathMapEstimate& estimate() const { return estimate_; }
  const PathMapCounters& counters() const { return counters_; }
  const PathMapMclParams& params() const { return params_; }

  struct Particle {
    double x, y, theta;  // map frame [m, rad]
    double log_w;        // normalized so that max = 0 after each update
  };
  const std::vector<Particle>& particles() const { return particles_; }
  /// Normalized weights (sum 1) of particles().
  void Weights(std::vector<double>* w) const;

 private:
  void Predict(const OdometryStep& odometry);
  void AddKeyframe();
  void BuildTrajectoryWindow();
  void Weight(const LandmarkObs* landmarks, size_t n, double path_gain);
  void NormalizeAndMaybeResample();
  void ComputeEstimate();
  double Gaussian() { return normal_(rng_); }

  PathMapMclParams params_;
  std::shared_ptr<const PathMapIndex> map_;
  FilterState state_ = FilterState::kNotInitialized;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};

  std::vector<Particle> particles_, resampled_;
  std::vector<double> weights_;

  // Odometry trajectory shared by all particles: ring of keyframes (pose in the odometry
  // frame, cumulative distance). A particle's past pose k is x_i * (T_odom_cur^-1 T_odom_k).
  struct Keyframe {
    SE2 T_odom_body;
    double distance_m;
  };
  std::vector<Keyframe> keyframes_;  // ring buffer
  size_t kf_head_ = 0, kf_count_ = 0;
  SE2 T_odom_body_;
  double distance_m_ = 0.0;
  double distance_at_update_m_ = 0.0;
  std::vector<SE2> window_T_cur_k_;
  std::vector<double> window_alpha_;

  std::vector<LandmarkObs> landmarks_;
  LandmarkScratch scratch_;
  std::vector<int> mode_bins_;  // scratch of the mode estimate
  std::vector<double> mode_bin_w_;
  std::vector<int64_t> mode_bin_key_;

  PathMapEstimate estimate_;
  PathMapCounters counters_;
};

}  // namespace maploc::pathmap
