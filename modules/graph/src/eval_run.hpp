#pragma once
// `maploc eval-run`: filter vs smoothed error against GROUND_TRUTH on a recorded run (issue 7).
#include <string>

namespace maploc::graph {

struct EvalRunArgs {
  std::string log;                              // run log recorded by `maploc run --record`
  std::string mcl_channel = "POSE_MCL";
  std::string smoothed_channel = "POSE_SMOOTHED";
  double budget_ms = 0;                         // graph solve budget [ms]; 0 = from the CONFIG message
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
};

/// Prints the table and the RESULT line; throws maploc::Error on a missing / unusable log.
int RunEvalRun(const EvalRunArgs& a, EvalRunSummary* summary = nullptr);

}  // namespace maploc::graph
