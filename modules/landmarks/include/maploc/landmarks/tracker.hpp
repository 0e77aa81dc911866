#pragma once
// Multi-target tracker of static 2-D landmarks (paper B, "landmark processing" of Fig. 1).
//
// One linear Kalman filter per track, state = landmark position in the odometry frame. Each
// scan: predict (odometry-drift process noise), gate (chi-square 2 dof), assign one-to-one
// (Hungarian or greedy; classes must match), update, then manage tracks: M-of-N confirmation,
// deletion after misses / low existence / out of range, a Bayesian existence probability
// (single-measurement IPDA), and running means of the detected width/height.
//
// Pure core: no LCM, no clock, no threads. Step() never throws and does not allocate once the
// buffers have grown to the largest scan seen (they are reserved for max_tracks up front).
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "maploc/common/se2.hpp"
#include "maploc/landmarks/params.hpp"

namespace maploc::landmarks {

/// One landmark detection in the vehicle frame (landmark_obs_t, one index).
struct Detection {
  double x_body_m = 0.0;                            // forward [m]
  double y_body_m = 0.0;                            // left [m]
  Eigen::Matrix2d cov_body = Eigen::Matrix2d::Zero();  // [m²]
  int class_id = 0;                                 // landmark_obs_t.CLASS_*
  double width_m = -1.0;                            // <= 0: unknown [m]
  double height_m = -1.0;                           // <= 0: unknown [m]
};

/// The detections of one sensor scan.
struct ObservationSet {
  int64_t utime = 0;  // capture time [us]
  std::vector<Detection> detections;
};

/// Where the vehicle was when the scan was taken, and how uncertain the motion since the
/// previous scan is. The absolute covariance of the odometry pose is deliberately NOT an
/// input: its common-mode part is the same for the tracks and the measurement in the odometry
/// frame; only the relative motion between scans moves the tracks against the vehicle.
struct MotionInput {
  SE2 T_odom_body;                                   // vehicle pose in the odometry frame at utime
  Eigen::Matrix3d cov_rel = Eigen::Matrix3d::Zero();  // cov of (x, y, theta) of T_prevbody_body,
                                                     // in the previous scan's body frame [m², rad²]
};

struct Track {
  int32_t id = -1;
  int class_id = 0;
  Eigen::Vector2d p_odom = Eigen::Vector2d::Zero();    // landmark position, odometry frame [m]
  Eigen::Matrix2d cov_odom = Eigen::Matrix2d::Zero();  // [m²]
  double existence = 0.0;   // probability that the landmark exists [0, 1]
  int hits = 0;             // associated detections so far
  int in_view_scans = 0;    // scans where the track was inside the field of view (incl. birth)
  int consecutive_misses = 0;
  bool confirmed = false;
  bool observed = false;                                 // associated in the latest scan
  Eigen::Vector2d z_body_last = Eigen::Vector2d::Zero();  // latest associated detection, body frame [m]
  double width_sum_m = 0.0, height_sum_m = 0.0;  // running means of the known dimensions
  int width_count = 0, height_count = 0;
  int64_t birth_utime = 0;
  int64_t last_hit_utime = 0;

  double WidthM() const { return width_count > 0 ? width_sum_m / width_count : -1.0; }
  double HeightM() const { return height_count > 0 ? height_sum_m / height_count : -1.0; }
};

enum class StepStatus {
  kOk = 0,
  kBadPose,       // non-finite or absurd pose / motion covariance: scan skipped, tracks untouched
  kTimeReversed,  // utime older than the previous scan: scan skipped
};

/// Cumulative counters since construction (published in STATS_LANDMARKS by the node).
struct TrackerCounters {
  int64_t scans = 0;
  int64_t scans_skipped = 0;
  int64_t detections = 0;
  int64_t invalid_detections = 0;  // non-finite or absurd coordinates / dimensions, NaN covariance
  int64_t bad_class = 0;           // class id outside 0 .. num_classes-1
  int64_t cov_defaulted = 0;       // finite covariance not positive definite: default sigma used
  int64_t dropped_detections = 0;  // beyond max_detections
  int64_t associations = 0;
  int64_t births = 0;
  int64_t births_dropped = 0;      // tracker full
  int64_t births_suppressed = 0;   // unassigned detection inside a confirmed track's gate
  int64_t confirmations = 0;
  int64_t deleted_tentative = 0;   // failed M-of-N
  int64_t deleted_misses = 0;
  int64_t deleted_existence = 0;
  int64_t deleted_range = 0;
};

/// What one Step did.
struct StepReport {
  StepStatus status = StepStatus::kOk;
  int num_detections = 0;
  int num_valid = 0;
  int num_associated = 0;
  int num_births = 0;
  int num_deleted = 0;
  int num_tracks = 0;
  int num_confirmed = 0;
  /// Per input detection: id of the track it updated or started; -1 when it was rejected,
  /// dropped or suppressed. Two entries never share a track id (one-to-one).
  std::vector<int32_t> detection_track_id;
};

class Tracker {
 public:
  /// Throws maploc::Error when the parameters do not validate.
  explicit Tracker(const TrackerParams& params);

  /// Processes one scan taken at `motion.T_odom_body`. Never throws.
  const StepReport& Step(const ObservationSet& obs, const MotionInput& motion);

  /// All live tracks (tentative and confirmed), in no particular order.
  const std::vector<Track>& tracks() const { return tracks_; }
  const TrackerCounters& counters() const { return counters_; }
  const TrackerParams& params() const { return params_; }
  const StepReport& last_report() const { return report_; }

  /// Whether a point given in the odometry frame lies inside the sensor's field of view.
  bool InView(const SE2& T_odom_body, const Eigen::Vector2d& p_odom) const;

 private:
  struct ValidDetection {
    int index = 0;  // into the input
    int class_id = 0;
    Eigen::Vector2d z_body, z_odom;
    Eigen::Matrix2d R_odom;
  };

  void Predict(const MotionInput& motion);
  int PrepareDetections(const ObservationSet& obs, const SE2& T_odom_body);
  void GateAndAssign();
  void UpdateTracks(const ObservationSet& obs, const SE2& T_odom_body);
  void BirthTracks(const ObservationSet& obs);
  void DeleteTracks(const SE2& T_odom_body);

  TrackerParams params_;
  double pd_pg_ = 0.0;  // P_D * P_G
  std::vector<Track> tracks_;
  std::vector<ValidDetection> dets_;
  std::vector<char> track_in_view_;
  std::vector<int> track_to_det_;  // per track: index into dets_, or -1
  std::vector<int> det_to_track_;  // per valid detection: track index, or -1
  std::vector<char> det_in_confirmed_gate_;
  // Assignment scratch (grows, never shrinks).
  std::vector<int> gated_tracks_, gated_dets_, det_col_;
  std::vector<double> cost_;
  std::vector<int> assignment_;
  std::vector<double> scratch_;            // full gated distance matrix
  std::vector<double> scratch_hungarian_;
  std::vector<int> scratch_int_;
  TrackerCounters counters_;
  StepReport report_;
  int32_t next_id_ = 0;
  int64_t last_utime_ = 0;
  bool have_last_utime_ = false;
  SE2 last_pose_;
};

}  // namespace maploc::landmarks
