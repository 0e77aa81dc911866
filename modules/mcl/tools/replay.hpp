#pragma once
// Replay of a scenario log through LocalizationFilters, in log order (the lockstep mode of
// DESIGN §5 for one module: one thread, no bus, bit-identical on every run), and the error
// statistics of the evaluator.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "maploc/common/se2.hpp"
#include "maploc/eval/error_stats.hpp"
#include "maploc/eval/trajectory_io.hpp"
#include "maploc/mcl/filter.hpp"
#include "maploc/runtime/log_dispatch.hpp"

namespace maploc::mcl {

struct StepRecord {
  int64_t utime = 0;
  double t_s = 0;            // since the first message [s]
  double distance_m = 0;     // ground-truth path length so far (jumps excluded) [m]
  SE2 gt;
  SE2 vo;                    // VO dead reckoning from the true initial pose
  double true_scale = NAN;   // mono: metres per VO unit over the last 20 m (from GT); NaN before 5 m
  // Mono: the same over the last scale_window_m of travel: the scale of the filter's matched
  // trajectory window, the quantity one similarity transform of that window estimates.
  double true_scale_window = NAN;
  std::vector<FilterOutput> out;  // one per filter
  std::vector<double> step_ms;
};

struct PlaceRecord {
  double t_s = 0;
  double x = 0, y = 0;
  double err_m = 0;
};

struct ReplayResult {
  std::vector<StepRecord> steps;
  std::vector<PlaceRecord> places;
  std::vector<std::string> filter_names;
  int64_t decode_errors = 0;      // events that did not decode, all channels (log.decode_errors)
  runtime::LogDispatchStats log;  // what was read: events, damaged stretches, truncation, first problem
  std::string config_yaml;
  // Recordings (ReadRecording): the graph's POSE_SMOOTHED and how many frames had their POSE_MCL.
  struct Smoothed {
    int64_t utime = 0;
    SE2 pose;
    double solve_ms = 0;  // the graph's solve time of this output (a measured time) [ms]
  };
  std::vector<Smoothed> smoothed;
  int64_t poses_matched = 0;
};

/// Replays the log through the filters (each gets identical inputs). Throws maploc::Error when
/// the log cannot be opened or is not an LCM log; a damaged one replays what it holds, with a
/// warning on stderr (file, damaged stretches, decode errors, first problem) and res.log filled.
/// scale_window_m: travel over which StepRecord::true_scale_window is measured (the filter's
/// window_length_m).
ReplayResult ReplayLog(const std::string& log_path, std::vector<LocalizationFilter*> filters,
                       const std::vector<std::string>& names, double scale_window_m = 100.0);

/// Reads a recording of the modules (`maploc run --record`, `maploc eval`): the scenario's
/// channels as ReplayLog, each filter's estimate per VO frame from its pose channel (POSE_MCL,
/// matched by utime) and the graph's POSE_SMOOTHED. Throws maploc::Error when the log cannot be
/// read; a damaged one is read as far as it goes, with a warning.
ReplayResult ReadRecording(const std::string& log_path, const std::vector<std::string>& pose_channels,
                           const std::vector<std::string>& names, double scale_window_m = 100.0);

/// Errors of one estimate over a run (paper A Table 1 columns + heading + time to localize).
struct ErrorStats {
  double mean_m = NAN, median_m = NAN, max_m = NAN, rmse_m = NAN;
  double heading_mean_deg = NAN, heading_median_deg = NAN, heading_max_deg = NAN;
  int n = 0;
};
ErrorStats ComputeStats(const std::vector<double>& pos_err, const std::vector<double>& head_err_deg);

// Time to localize and TUM files: the evaluator library's.
using eval::TimeToLocalize;
using eval::WriteTumTrajectory;

}  // namespace maploc::mcl
