// `maploc eval-run --log RUN.lcm`: filter vs smoothed position error of a recorded online run.
//
// Reads a run log recorded by `maploc run ... --record` (GROUND_TRUTH from the scenario,
// POSE_MCL from the filter, POSE_SMOOTHED from the graph, STATS_GRAPH when the run was not in
// lockstep), matches each estimate to the ground-truth frame with the same utime (both carry
// the capture time of the VO frame they describe) and prints the planar position error per
// estimator. The filter is reported twice: on all its outputs after the first STATE_OK and on
// exactly the utimes the graph published (the paired comparison, the one that decides).
// Graph timing: STATS_GRAPH step p99 when recorded; lockstep records leave STATS_* out (they are
// wall-clock), so then the p99 of POSE_SMOOTHED.solve_ms (the Optimize() time of each step).
#include "eval_run.hpp"

#include <algorithm>
#include <array>
#include <iterator>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"
#include "maploc/eval/error_stats.hpp"
#include "maploc/config_t.hpp"
#include "maploc/ground_truth_t.hpp"
#include "maploc/module_stats_t.hpp"
#include "maploc/pose_mcl_t.hpp"
#include "maploc/pose_smoothed_t.hpp"
#include "maploc/runtime/log_dispatch.hpp"

namespace maploc::graph {
namespace {

using eval::ErrorStats;
using eval::SummarizeErrors;

/// `max_solve_ms: X` of the graph section (builder.solver) in the effective config YAML (CONFIG
/// message), or NAN.
double BudgetFromConfig(const std::string& yaml) {
  const size_t g = yaml.find("\n  graph:");
  if (g == std::string::npos) return NAN;
  const size_t k = yaml.find("max_solve_ms:", g);
  if (k == std::string::npos) return NAN;
  return std::atof(yaml.c_str() + k + 13);
}

}  // namespace

double ErrorCorrelationTime(const std::vector<std::array<double, 2>>& errors, double dt_s) {
  const size_t n = errors.size();
  if (n < 3 || !(dt_s > 0)) return NAN;
  double mx = 0, my = 0;
  for (const auto& e : errors) {
    mx += e[0];
    my += e[1];
  }
  mx /= n;
  my /= n;
  auto r = [&](size_t lag) {
    double s = 0;
    for (size_t t = 0; t + lag < n; ++t) s += (errors[t][0] - mx) * (errors[t + lag][0] - mx) +
                                             (errors[t][1] - my) * (errors[t + lag][1] - my);
    return s / (n - lag);
  };
  const double r0 = r(0);
  if (!(r0 > 0)) return NAN;
  for (size_t lag = 1; lag < n / 2; ++lag) {
    if (r(lag) < std::exp(-1.0) * r0) return lag * dt_s;
  }
  return NAN;
}

namespace {

/// What a run log holds for the evaluation.
struct RunLog {
  std::map<int64_t, ground_truth_t> gt;
  std::vector<pose_mcl_t> mcl;
  std::vector<pose_smoothed_t> sm;
  std::vector<double> stats_p99;
  long long stats_budget_hits = -1, stats_misses = 0, resets = -1;
  double budget_ms = 0;
  std::string counters;  // of the last STATS_GRAPH report
  size_t bad = 0;        // undecodable messages
};

RunLog ReadRunLog(const EvalRunArgs& a) {
  if (!std::filesystem::exists(a.log)) throw Error(a.log + ": run log not found");
  RunLog r;
  r.budget_ms = a.budget_ms;
  runtime::LogDispatch log;
  log.On<ground_truth_t>("GROUND_TRUTH", [&](const ground_truth_t& m) {
    if (m.has_map_pose) r.gt[m.utime] = m;
  });
  log.On<pose_mcl_t>(a.mcl_channel, [&](const pose_mcl_t& m) { r.mcl.push_back(m); });
  log.On<pose_smoothed_t>(a.smoothed_channel, [&](const pose_smoothed_t& m) { r.sm.push_back(m); });
  log.On<module_stats_t>("STATS_GRAPH", [&](const module_stats_t& m) {
    if (m.steps > 0) r.stats_p99.push_back(m.step_p99_ms);
    r.stats_misses = m.deadline_misses;
    r.counters.clear();
    for (int i = 0; i < m.num_counters; ++i) {
      r.counters += " " + m.counter_names[i] + "=" + std::to_string(m.counter_values[i]);
      if (m.counter_names[i] == "time_budget_hits") r.stats_budget_hits = m.counter_values[i];
      if (m.counter_names[i] == "resets") r.resets = m.counter_values[i];
    }
  });
  log.On<config_t>("CONFIG", [&](const config_t& m) {
    if (r.budget_ms > 0) return;  // --budget-ms, or the first CONFIG that names one, decides
    const double b = BudgetFromConfig(m.yaml);
    if (b > 0) r.budget_ms = b;
  });
  const runtime::LogDispatchStats read = log.Run(a.log);  // throws naming the log: not an LCM log
  r.bad = static_cast<size_t>(read.total_decode_errors());
  // A damaged run log is still evaluated on what it holds; say what was lost first.
  if (!read.clean()) std::fprintf(stderr, "warning: %s\n", read.Summary().c_str());
  if (r.gt.empty()) throw Error(a.log + ": no GROUND_TRUTH with a map pose (record a scenario replay)");
  if (r.mcl.empty()) throw Error(a.log + ": no " + a.mcl_channel + " messages (was the mcl module running?)");
  if (r.sm.empty()) throw Error(a.log + ": no " + a.smoothed_channel + " messages (was the graph module running?)");
  if (!(r.budget_ms > 0)) r.budget_ms = 60.0;  // OnlineSolverOptions().max_solve_ms
  return r;
}

/// Planar position error of an estimate at utime against the ground truth of that frame.
bool ErrorAt(const RunLog& r, int64_t utime, double x, double y, double* e) {
  const auto it = r.gt.find(utime);
  if (it == r.gt.end()) return false;
  *e = std::hypot(x - it->second.x, y - it->second.y);
  return true;
}

/// The errors of both estimators: the filter's on all its outputs after its first STATE_OK,
/// and both on the utimes the graph published (paired).
struct Errors {
  std::vector<double> filter_all, filter_paired, smoothed, solve_ms;
  std::map<int64_t, double> filter_by_utime;
  size_t unmatched = 0;
  double corr_s = NAN;
  long long budget_hits_msg = 0, restarts = 0;
};

void ScoreFilter(const RunLog& r, Errors* out) {
  std::map<int64_t, std::array<double, 2>> filter_vec_by_utime;
  bool ok_seen = false;
  for (const auto& m : r.mcl) {
    ok_seen = ok_seen || m.state == pose_mcl_t::STATE_OK;
    if (!ok_seen) continue;
    double e;
    if (!ErrorAt(r, m.utime, m.x, m.y, &e)) {
      ++out->unmatched;
      continue;
    }
    out->filter_all.push_back(e);
    out->filter_by_utime[m.utime] = e;
    const ground_truth_t& g = r.gt.at(m.utime);
    filter_vec_by_utime[m.utime] = {m.x - g.x, m.y - g.y};
  }
  std::vector<std::array<double, 2>> filter_vec;
  std::vector<double> intervals_s;
  for (auto it = filter_vec_by_utime.begin(); it != filter_vec_by_utime.end(); ++it) {
    filter_vec.push_back(it->second);
    if (it != filter_vec_by_utime.begin()) intervals_s.push_back((it->first - std::prev(it)->first) * 1e-6);
  }
  out->corr_s = intervals_s.empty() ? NAN : ErrorCorrelationTime(filter_vec, Percentile(intervals_s, 50.0));
}

void ScoreSmoothed(const RunLog& r, const std::string& series_csv, Errors* out) {
  std::FILE* series = series_csv.empty() ? nullptr : std::fopen(series_csv.c_str(), "w");
  if (!series_csv.empty() && series == nullptr) throw Error(series_csv + ": cannot open for writing");
  if (series) std::fprintf(series, "t_s,filter_m,smoothed_m,poses\n");
  const auto& sm = r.sm;
  for (size_t i = 1; i < sm.size(); ++i) out->restarts += sm[i].num_poses < sm[i - 1].num_poses;
  for (const auto& m : sm) {
    out->solve_ms.push_back(m.solve_ms);
    out->budget_hits_msg += m.termination == pose_smoothed_t::TERMINATION_TIME_BUDGET;
    const auto f = out->filter_by_utime.find(m.utime);
    double e;
    if (f == out->filter_by_utime.end() || !ErrorAt(r, m.utime, m.x, m.y, &e)) {
      ++out->unmatched;
      continue;
    }
    out->smoothed.push_back(e);
    out->filter_paired.push_back(f->second);
    if (series) std::fprintf(series, "%.2f,%.3f,%.3f,%d\n", (m.utime - sm.front().utime) * 1e-6, f->second, e, m.num_poses);
  }
  if (series) std::fclose(series);
}

}  // namespace

int RunEvalRun(const EvalRunArgs& a, EvalRunSummary* summary) {
  const RunLog log = ReadRunLog(a);
  Errors err;
  ScoreFilter(log, &err);
  ScoreSmoothed(log, a.series_csv, &err);
  const ErrorStats fa = SummarizeErrors(err.filter_all), fp = SummarizeErrors(err.filter_paired), ss = SummarizeErrors(err.smoothed);
  const bool from_stats = !log.stats_p99.empty();
  const double p99 = from_stats ? *std::max_element(log.stats_p99.begin(), log.stats_p99.end())
                                : Percentile(err.solve_ms, 99.0);
  const double max_ms = *std::max_element(err.solve_ms.begin(), err.solve_ms.end());
  const long long hits = log.stats_budget_hits >= 0 ? log.stats_budget_hits : err.budget_hits_msg;
  const pose_smoothed_t& last = log.sm.back();
  const double budget_ms = log.budget_ms;

  std::printf("run log %s: %zu ground-truth frames, %zu %s, %zu %s (%zu unmatched, %zu undecodable)\n",
              a.log.c_str(), log.gt.size(), log.mcl.size(), a.mcl_channel.c_str(), log.sm.size(),
              a.smoothed_channel.c_str(), err.unmatched, log.bad);
  std::printf("%-28s %7s %9s %9s %9s %9s\n", "position error [m]", "n", "mean", "median", "max", "rmse");
  auto row = [](const char* name, const ErrorStats& s) {
    std::printf("%-28s %7d %9.3f %9.3f %9.3f %9.3f\n", name, s.n, s.mean, s.median, s.max, s.rmse);
  };
  row("filter (all, after OK)", fa);
  row("filter (at graph outputs)", fp);
  row("smoothed", ss);
  std::printf("graph step: p99 %.2f ms (%s), max solve %.2f ms, budget %.1f ms, budget hits %lld%s\n", p99,
              from_stats ? "max over STATS_GRAPH reports" : "POSE_SMOOTHED.solve_ms, no STATS_GRAPH in the log",
              max_ms, budget_ms, hits, from_stats ? (", deadline misses " + std::to_string(log.stats_misses)).c_str() : "");
  std::printf("graph at the end: %d poses, %d landmarks, chi2 %.3f%s; restarts seen (pose count drops) %lld\n",
              last.num_poses, last.num_landmarks, last.chi2,
              log.resets >= 0 ? (", resets " + std::to_string(log.resets)).c_str() : "", err.restarts);
  if (!log.counters.empty()) std::printf("graph counters:%s\n", log.counters.c_str());
  std::printf("filter error correlation time (autocorrelation < 1/e): %.1f s\n", err.corr_s);
  JsonObject r;
  r.Add("log", a.log)
      .Add("filter_mean_m", fp.mean)
      .Add("filter_all_mean_m", fa.mean)
      .Add("filter_rmse_m", fp.rmse)
      .Add("smoothed_mean_m", ss.mean)
      .Add("smoothed_rmse_m", ss.rmse)
      .Add("smoothed_max_m", ss.max)
      .Add("paired", static_cast<long long>(ss.n))
      .Add("graph_step_p99_ms", p99)
      .Add("graph_budget_ms", budget_ms)
      .Add("graph_budget_hits", hits)
      .Add("poses", last.num_poses)
      .Add("landmarks", last.num_landmarks)
      .Add("filter_error_corr_s", err.corr_s)
      .Add("graph_restarts", err.restarts)
      .AddBool("smoothed_better", ss.mean < fp.mean);
  PrintResult(r);
  if (summary) {
    summary->filter_mean_m = fp.mean;
    summary->filter_all_mean_m = fa.mean;
    summary->smoothed_mean_m = ss.mean;
    summary->paired = ss.n;
    summary->graph_step_p99_ms = p99;
    summary->graph_budget_ms = budget_ms;
    summary->graph_budget_hits = hits;
    summary->poses = last.num_poses;
    summary->landmarks = last.num_landmarks;
    summary->filter_error_corr_s = err.corr_s;
  }
  return 0;
}

}  // namespace maploc::graph
