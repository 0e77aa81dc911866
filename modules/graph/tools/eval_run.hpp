#pragma once
// `maploc eval-run`: filter vs smoothed error against GROUND_TRUTH on a recorded run.
#include <array>
#include <string>
#include <vector>

namespace maploc::graph {

struct EvalRunArgs {
  std::string log;                              // run log recorded by `maploc run --record`
  std::string mcl_channel = "POSE_MCL";
  std::string smoothed_channel = "POSE_SMOOTHED";
  double budget_ms = 0;                         // graph solve budget [ms]; 0 = from the CONFIG message
  std::string series_csv;                       // optional per-output error series
};

/// What the RESULT line carries (errors are planar position errors [m]).
struct EvalRunSummary {
  double filter_mean_m = 0;      // POSE_MCL at the utimes of POSE_SMOOTHED (paired)
  double filter_all_mean_m = 0;  // every POSE_MCL from its first STATE_OK on
  double smoothed_mean_m = 0;
  size_t paired = 0;
  double graph_step_p99_ms = 0, graph_budget_ms = 0;
  long long graph_budget_hits = 0;
  int poses = 0, landmarks = 0;
  /// Correlation time of the filter's position error (after its first STATE_OK): the first lag
  /// at which the normalised autocorrelation of the mean-removed error vector drops below 1/e,
  /// times the median output interval [s]; NAN when undefined. What BuilderParams::
  /// prior_correlation_s should be set to.
  double filter_error_corr_s = 0;
};

/// The correlation time above for error vectors sampled every dt_s (in time order).
double ErrorCorrelationTime(const std::vector<std::array<double, 2>>& errors, double dt_s);

/// Prints the table and the RESULT line; throws maploc::Error on a missing / unusable log.
int RunEvalRun(const EvalRunArgs& a, EvalRunSummary* summary = nullptr);

}  // namespace maploc::graph
