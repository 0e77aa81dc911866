#pragma once
// `maploc landmarks eval`: runs the tracker over a recorded or generated log (VO_DELTA +
// LANDMARK_OBS, as the node would) and scores it against GROUND_TRUTH and the true landmark
// positions in the map frame (a features CSV, or the map's OSM features).
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "landmarks_node.hpp"

namespace maploc::landmarks {

struct TruthFeature {
  Eigen::Vector2d p_map = Eigen::Vector2d::Zero();  // [m]
  int class_id = -1;                                 // -1: any class
};

/// CSV with a header line and columns x_m,y_m[,class_id] (map frame). Throws maploc::Error
/// naming the file, line and column of a malformed row.
std::vector<TruthFeature> ReadTruthFeatures(const std::string& path);

struct EvalOptions {
  std::string log_path;
  double match_radius_m = 2.0;   // a confirmed track within this of a true feature is a true track [m]
  double recall_after_s = 1.0;   // a feature counts as missed if in range this long without a track [s]
  /// Range of the detector for the recall [m]: a feature farther than this cannot be detected,
  /// so it is not a miss of the tracker. <= 0: the log's CONFIG `lm_range_m` (what `maploc
  /// scenario` simulated) when present, else the tracker's max_range_m.
  double detection_range_m = -1.0;
};

struct EvalResult {
  int64_t scans = 0, scans_no_truth = 0, detections = 0;
  double mean_confirmed = 0;     // confirmed tracks per scan
  double precision = 0;          // confirmed-track samples within match_radius of a feature
  double recall = 0;             // in-range feature samples (after recall_after_s) with a track
  double detection_range_m = 0;  // the range the recall used [m]
  double rmse_m = 0;             // of matched confirmed tracks, map frame via the true pose
  double mean_nees = 0;          // of the same, with the track covariance rotated to the map
  double frac_nees_99 = 0;       // share of matched samples with NEES < 9.21
  int distinct_false = 0;        // distinct confirmed track ids that never matched a feature
  int distinct_true = 0;
  double step_p50_us = 0, step_p99_us = 0, step_max_us = 0;
  TrackerCounters counters;
  OdometryCounters odometry;
};

/// Replays the log through OdometryBuffer + Tracker with `params`. Throws maploc::Error for an
/// unreadable log or one without LANDMARK_OBS / VO_DELTA / GROUND_TRUTH.
EvalResult EvaluateLog(const EvalOptions& options, const NodeParams& params,
                       const std::vector<TruthFeature>& features);

}  // namespace maploc::landmarks
