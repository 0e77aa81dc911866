// `maploc eval`: generate -> replay in lockstep -> evaluate (paper A Table 1, heading error, time
// to localize, re-initialisations, PNGs, Fig. 2 for mono, TUM trajectories, RESULT line).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <random>

#include <fmt/format.h>
#include <opencv2/core.hpp>

#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"
#include "maploc/map/map.hpp"
#include "maploc/mcl/filter.hpp"
#include "maploc/mcl/pathmap/pathmap_config.hpp"
#include "maploc/mcl/road_mcl.hpp"
#include "maploc/common/time.hpp"
#include "maploc/runtime/log_dispatch.hpp"
#include "maploc/runtime/params.hpp"
#include "maploc/runtime/runtime.hpp"
#include "mcl_tools.hpp"
#include "replay.hpp"
#include "unmap.hpp"
#include "maploc/sim/scenario.hpp"

namespace maploc::mcl {

namespace fs = std::filesystem;

namespace {

struct EvalOptions {
  std::string data, seq = "00", vo = "stereo", mode, out, log, config;
  std::vector<std::string> params;  // --param
  bool ugd = true;                  // mono: also run the UGD baseline (Fig. 2)
  double init_pose_sigma_m = -1;    // --init-pose: >= 0 starts the filters from the true pose + noise
  double init_heading_sigma_deg = -1;
  bool png = true;
  ScenarioParams scenario;
  std::vector<std::string> unmap;  // --unmap M,LEN
  double unmap_radius_m = 12.0;    // road points this close to a cut stretch's path are removed [m]
};

// What the lockstep run of the modules did.
struct ModulesRun {
  std::string record_path;
  std::vector<std::string> ran, skipped;
  double wall_s = 0;
  std::string problem;
};

// The setup's modules in lockstep on the scenario log, in-process (runtime::Runtime, as
// `maploc run --replay LOG --lockstep --record OUT`), recorded for scoring.
ModulesRun RunModules(const EvalConfig& ec, const std::string& log_path, const std::string& record_path) {
  ModulesRun m;
  m.record_path = record_path;
  runtime::Runtime rt(ec.cfg, true, runtime::LogChannels(log_path));
  m.ran = rt.ModuleNames();
  m.skipped = rt.SkippedByLog();
  runtime::RunOptions ro;
  ro.mode = runtime::RunOptions::Mode::kLockstep;
  ro.replay_log = log_path;
  ro.record_path = record_path;
  ro.progress = false;
  ro.quiet = true;
  std::atomic<bool> stop{false};
  Stopwatch sw;
  const int rc = rt.Run(ro, stop);
  m.wall_s = sw.ElapsedMs() * 1e-3;
  if (rc != 0) m.problem = rt.summary().problem;
  return m;
}

// The setup of --mode: config/pathmap.yaml for pathmap and both (paper B needs the landmarks
// module), config/kitti_stereo.yaml otherwise; from
// the directory maploc is started in (the configs' paths are relative to it), else the checkout's.
std::string DefaultEvalConfig(const std::string& mode) {
  const std::string rel = mode == "pathmap" || mode == "both" ? "config/pathmap.yaml" : "config/kitti_stereo.yaml";
  if (fs::exists(rel)) return rel;
  return (fs::path(MAPLOC_SOURCE_DIR) / rel).string();
}

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

// The scored estimates: one per mcl instance (EvalInstances order), as the tables name them.
struct EvalFilters {
  std::vector<std::string> names;
  int ugd_index = -1;
  std::string pathmap_engine = "window";
  double scale_window_m = 0.0;  // the main filter's window_length_m (mono scale reference)
};

cv::Mat RoadRaster(const map::Map& m, double* x0, double* y0, double* res) {
  const auto& dt = m.distance();
  const int step = std::max(1, static_cast<int>(std::ceil(2000.0 / std::max(dt.width(), dt.height()))));
  (void)step;
  cv::Mat img(dt.height(), dt.width(), CV_8U, cv::Scalar(0));
  for (int iy = 0; iy < dt.height(); ++iy)
    for (int ix = 0; ix < dt.width(); ++ix)
      if (dt.CellDistance(ix, iy) < 2.0f) img.at<uint8_t>(iy, ix) = 255;
  *x0 = dt.origin_map().x();
  *y0 = dt.origin_map().y();
  *res = dt.resolution_m();
  return img;
}

struct FilterEval {
  std::string name;
  ErrorStats integrated, on_road, all_after_init;
  ErrorStats in_range;  // integrated frames with >= 1 map feature within lm_range_m of the truth
  double ttl_s = NAN;
  double first_ok_error_m = NAN;  // error on the first frame the filter reports OK (NaN: never OK) [m]
  double capture_s = NAN;  // longest stretch with error > kCaptureErrorM from ttl_s on [s]
  double wrong_ok_s = 0;   // time reported OK with error > kCaptureErrorM, whole run [s]
  int reinits = 0;
  double step_p50_ms = 0, step_p99_ms = 0;
  std::vector<double> err;
  double scale_cover = NAN, scale_n = 0;  // mono: coverage of the true scale (20 m) after localization
  double scale_cover_window = NAN;        // ... of the true scale over the filter's window
};

// Capture: the filter holds a wrong hypothesis (error above this) for a while after it localized [m].
constexpr double kCaptureErrorM = 20.0;

// Longest time from t_from on during which err stays above thr (a lost or NaN estimate counts as
// above) [s]; NaN when t_from is NaN (never localized).
double LongestAbove(const std::vector<double>& t, const std::vector<double>& err, double t_from, double thr) {
  if (!std::isfinite(t_from)) return NAN;
  double longest = 0, start = NAN;
  for (size_t i = 0; i < t.size(); ++i) {
    if (t[i] < t_from) continue;
    const bool above = !(err[i] <= thr);
    if (above && std::isnan(start)) start = t[i];
    if (!std::isnan(start)) longest = std::max(longest, t[i] - start);  // until the first frame below
    if (!above) start = NAN;
  }
  return longest;
}

// Time the filter reports OK while its error exceeds thr, over the whole run (before, without or
// after localizing): what a user who trusts the state is misled by [s].
double WrongOkTime(const ReplayResult& r, size_t fi, const std::vector<double>& err, double thr) {
  double sum = 0;
  for (size_t i = 1; i < r.steps.size(); ++i)
    if (r.steps[i].out[fi].state == FilterState::kOk && !(err[i] <= thr)) sum += r.steps[i].t_s - r.steps[i - 1].t_s;
  return sum;
}

FilterEval Evaluate(const ReplayResult& r, size_t fi, bool mono, bool ugd, const std::vector<bool>& in_range) {
  FilterEval e;
  e.name = r.filter_names[fi];
  std::vector<double> t, err, herr;
  for (const auto& s : r.steps) {
    const FilterOutput& o = s.out[fi];
    t.push_back(s.t_s);
    if (o.state == FilterState::kNotInitialized) {
      err.push_back(NAN);
      herr.push_back(NAN);
    } else {
      err.push_back(std::hypot(o.x - s.gt.x, o.y - s.gt.y));
      herr.push_back(std::abs(WrapAngle(o.heading_rad - s.gt.theta)) * 180.0 / M_PI);
    }
  }
  e.err = err;
  // Localized from the first frame on which the filter itself reports OK (paper A's state
  // machine: NOT_INITIALIZED -> initialisation -> OK) and the error then stays < 10 m for 30 s.
  std::vector<double> err_ttl = err;
  bool seen_ok = false;
  for (size_t i = 0; i < err_ttl.size(); ++i) {
    if (!seen_ok && r.steps[i].out[fi].state == FilterState::kOk) e.first_ok_error_m = err[i];
    seen_ok = seen_ok || r.steps[i].out[fi].state == FilterState::kOk;
    if (!seen_ok) err_ttl[i] = NAN;
  }
  e.ttl_s = TimeToLocalize(t, err_ttl);
  std::vector<double> pi, hi, po, ho, pa, ha, pr, hr;
  int covered = 0, covered_window = 0, counted = 0;
  for (size_t i = 0; i < t.size(); ++i) {
    if (std::isfinite(err[i])) { pa.push_back(err[i]); ha.push_back(herr[i]); }
    if (!std::isfinite(e.ttl_s) || t[i] < e.ttl_s) continue;
    pi.push_back(err[i]);
    hi.push_back(herr[i]);
    if (i < in_range.size() && in_range[i]) { pr.push_back(err[i]); hr.push_back(herr[i]); }
    const FilterOutput& o = r.steps[i].out[fi];
    if (o.state != FilterState::kOffRoad) { po.push_back(err[i]); ho.push_back(herr[i]); }
    if (mono && o.measurement_applied && std::isfinite(r.steps[i].true_scale) &&
        std::isfinite(r.steps[i].true_scale_window)) {
      // GGD: mean +- 3 sigma; UGD: the interval [a, b] moment-matched, mean +- sqrt(3) sigma.
      const double half = (ugd ? std::sqrt(3.0) : 3.0) * o.scale_std;
      covered += std::abs(r.steps[i].true_scale - o.scale_mean) <= half;
      covered_window += std::abs(r.steps[i].true_scale_window - o.scale_mean) <= half;
      ++counted;
    }
  }
  e.integrated = ComputeStats(pi, hi);
  e.capture_s = LongestAbove(t, err, e.ttl_s, kCaptureErrorM);
  e.wrong_ok_s = WrongOkTime(r, fi, err, kCaptureErrorM);
  e.on_road = ComputeStats(po, ho);
  e.all_after_init = ComputeStats(pa, ha);
  e.in_range = ComputeStats(pr, hr);
  if (!r.steps.empty()) e.reinits = r.steps.back().out[fi].reinit_count;
  std::vector<double> ms;
  for (const auto& s : r.steps) ms.push_back(s.step_ms[fi]);
  e.step_p50_ms = Percentile(ms, 50);
  e.step_p99_ms = Percentile(ms, 99);
  if (counted > 0) {
    e.scale_cover = static_cast<double>(covered) / counted;
    e.scale_cover_window = static_cast<double>(covered_window) / counted;
    e.scale_n = counted;
  }
  return e;
}

void PrintRow(const std::string& name, const ErrorStats& s) {
  fmt::print("  {:<34s} {:8.2f} {:8.2f} {:8.2f} {:8.2f}   {:7d}\n", name, s.mean_m, s.median_m, s.max_m,
             s.heading_mean_deg, s.n);
}

// What one run of `maploc eval` computed, for the table, the outputs and the RESULT line.
struct EvalRun {
  EvalOptions opt;
  bool mono = false;
  std::string out_dir, log_path;
  std::shared_ptr<const map::Map> m;  // the map the filter and the scenario get (cut by --unmap)
  std::vector<UnmapStretch> unmap;
  UnmapSummary unmap_summary;
  std::vector<double> unmap_recover_s;  // per stretch: re-entry -> error < 5 m held 10 s [s]
  ScenarioSummary ss;
  EvalFilters ef;
  ReplayResult r;
  ErrorStats vo, pr;
  std::vector<double> vo_err;
  ScenarioParams fsp;  // the scenario's features (CSV or OSM) as LoadScenarioFeatures resolved them
  long long n_in_range = 0;
  std::vector<FilterEval> evals;
  double kidnap_recovery_s = NAN;
  ModulesRun run;
  std::string config_file, mode;
  ErrorStats smoothed;  // the graph's POSE_SMOOTHED from the main filter's time to localize on
  double drive_s = 0;
};

// Errors of the VO and place matches, frames with features in range, and each filter's rows.
void EvaluateRun(EvalRun* x) {
  const ReplayResult& r = x->r;
  std::vector<double> vo_herr, pr_err;
  for (const auto& s : r.steps) {
    x->vo_err.push_back(std::hypot(s.vo.x - s.gt.x, s.vo.y - s.gt.y));
    vo_herr.push_back(std::abs(WrapAngle(s.vo.theta - s.gt.theta)) * 180.0 / M_PI);
  }
  for (const auto& p : r.places) pr_err.push_back(p.err_m);
  x->pr = ComputeStats(pr_err, {});
  x->vo = ComputeStats(x->vo_err, vo_herr);
  // Frames where paper B's landmark term can act: >= 1 map feature (the scenario's: CSV or OSM)
  // within the detection range of the true pose.
  x->fsp = x->opt.scenario;
  const map::FeatureIndex features = LoadScenarioFeatures(*x->m, &x->fsp);
  std::vector<bool> in_range;
  for (const auto& s : r.steps)
    in_range.push_back(!features.WithinRadius(s.gt.translation(), x->opt.scenario.lm_range_m).empty());
  x->n_in_range = std::count(in_range.begin(), in_range.end(), true);
  for (size_t i = 0; i < x->ef.names.size(); ++i)
    x->evals.push_back(Evaluate(r, i, x->mono, static_cast<int>(i) == x->ef.ugd_index, in_range));
  // The graph's smoothed pose at its outputs (each stamped with a VO frame's utime), from the main
  // filter's time to localize on: the graph follows that filter.
  std::map<int64_t, size_t> frame;
  for (size_t i = 0; i < r.steps.size(); ++i) frame[r.steps[i].utime] = i;
  std::vector<double> se, sh;
  for (const auto& m : r.smoothed) {
    const auto it = frame.find(m.utime);
    if (it == frame.end() || x->evals.empty() || !(r.steps[it->second].t_s >= x->evals[0].ttl_s)) continue;
    const SE2& g = r.steps[it->second].gt;
    se.push_back(std::hypot(m.pose.x - g.x, m.pose.y - g.y));
    sh.push_back(std::abs(WrapAngle(m.pose.theta - g.theta)) * 180.0 / M_PI);
  }
  x->smoothed = ComputeStats(se, sh);
}

void PrintTable(const EvalRun& x) {
  const EvalOptions& opt = x.opt;
  const ReplayResult& r = x.r;
  const ScenarioSummary& ss = x.ss;
  const std::vector<FilterEval>& evals = x.evals;
  const double scale_window_m = x.ef.scale_window_m;
  const int ugd_index = x.ef.ugd_index;
  const ScenarioParams& fsp = x.fsp;
  const std::string& log_path = x.log_path;
  const ErrorStats& pr = x.pr;
  const ErrorStats& vo = x.vo;
  const long long n_in_range = x.n_in_range;
  fmt::print("maploc eval: seq {} ({} VO{}), {} steps, {:.0f} m, log {}\n", opt.seq, opt.vo,
             opt.scenario.odometry_path.empty() ? "" : ", real odometry " + fs::path(opt.scenario.odometry_path).filename().string(),
             r.steps.size(), r.steps.back().distance_m, log_path);
  if (ss.frames > 0 && ss.kidnap_frame < 0)
    fmt::print("  generated VO: KITTI metric t_rel {:.2f} %  r_rel {:.4f} deg/m; {} place matches ({} aliased)\n",
               ss.vo_t_rel_pct, ss.vo_r_rel_deg_per_m, ss.place_msgs, ss.place_aliased);
  fmt::print("  modules ({}): {} in lockstep{}; {:.1f} s of drive in {:.1f} s = {:.1f}x real time; recorded {}\n",
             x.config_file, Join(x.run.ran),
             x.run.skipped.empty() ? "" : " (not run, the log holds their outputs: " + Join(x.run.skipped) + ")",
             x.drive_s, x.run.wall_s, x.drive_s / x.run.wall_s, x.run.record_path);
  fmt::print("\n  Table 1 (paper A)                    mean   median      max  head[deg]  frames\n");
  PrintRow("place recognition (all matches)", pr);
  PrintRow("visual odometry (true start pose)", vo);
  for (const auto& e : evals) {
    PrintRow(e.name + ": road-constrained, on road", e.on_road);
    PrintRow(e.name + ": integrated", e.integrated);
    PrintRow(e.name + ": every frame after init", e.all_after_init);
    PrintRow(e.name + ": integrated, features in range", e.in_range);
    fmt::print("  {:<34s} time to localize {:.1f} s, re-inits {}, step p50 {:.3f} ms p99 {:.3f} ms\n", "",
               e.ttl_s, e.reinits, e.step_p50_ms, e.step_p99_ms);
    fmt::print("  {:<34s} capture (longest stretch > {:.0f} m after localized) {:.1f} s; said OK while > {:.0f} m off "
               "{:.1f} s\n", "", kCaptureErrorM, e.capture_s, kCaptureErrorM, e.wrong_ok_s);
    if (std::isfinite(e.scale_cover))
      fmt::print("  {:<34s} true scale over the last {:.0f} m (the filter's window) inside the {} on {:.1f} % of {}\n"
                 "  {:<34s} updates; over the last 20 m (runs ahead of the window when the scale moves): {:.1f} %\n",
                 "", scale_window_m,
                 static_cast<int>(&e - &evals[0]) == ugd_index ? "UGD interval [a, b]" : "GGD 3-sigma interval",
                 100.0 * e.scale_cover_window, static_cast<int>(e.scale_n), "", 100.0 * e.scale_cover);
  }
  if (x.smoothed.n > 0) PrintRow("graph: smoothed (its outputs)", x.smoothed);
  fmt::print("  (integrated / on-road rows: frames from the time to localize on, error < 10 m held 30 s)\n");
  fmt::print("  (features in range: integrated frames with >= 1 map feature within {:.0f} m of the truth; {} of {} "
             "frames; features: {})\n",
             opt.scenario.lm_range_m, n_in_range, r.steps.size(),
             fsp.features_csv.empty() ? std::string("OSM point features")
                                      : fsp.features_csv + (fsp.features_simulated ? " (SIMULATED)" : " (surveyed)"));
}

// Kidnapping: time from the jump until the error is < 5 m and stays so for 10 s.
double KidnapRecovery(const EvalRun& x) {
  const ScenarioSummary& ss = x.ss;
  const ReplayResult& r = x.r;
  const std::vector<FilterEval>& evals = x.evals;
  double kidnap_recovery_s = NAN;
  if (ss.kidnap_frame > 0 && ss.kidnap_frame - 1 < static_cast<int>(r.steps.size())) {
    const double tk = r.steps[ss.kidnap_frame - 1].t_s;
    std::vector<double> tt, ee;
    for (size_t i = 0; i < r.steps.size(); ++i)
      if (r.steps[i].t_s >= tk) { tt.push_back(r.steps[i].t_s); ee.push_back(evals[0].err[i]); }
    kidnap_recovery_s = TimeToLocalize(tt, ee, 5.0, 10.0) - tk;
    fmt::print("  kidnapping: ground truth jumped {:.0f} m at t = {:.1f} s; error back under 5 m (held 10 s) after {:.1f} s\n",
               ss.kidnap_jump_m, tk, kidnap_recovery_s);
  }
  return kidnap_recovery_s;
}

// --unmap: per stretch, from the first frame after it on which the truth is back within
// kReentryRoadM of a (mapped) road until the error is < 5 m and stays so for 10 s (as the
// kidnapping recovery); NaN when that never happens.
void UnmapRecovery(EvalRun* x) {
  constexpr double kReentryRoadM = 5.0;
  const ReplayResult& r = x->r;
  for (size_t k = 0; k < x->unmap.size(); ++k) {
    const UnmapStretch& u = x->unmap[k];
    size_t i0 = r.steps.size();
    for (size_t i = 0; i < r.steps.size(); ++i)
      if (r.steps[i].distance_m >= u.start_m + u.length_m &&
          x->m->distance().Distance(r.steps[i].gt.x, r.steps[i].gt.y) <= kReentryRoadM) { i0 = i; break; }
    std::vector<double> tt, ee, in_err;
    for (size_t i = 0; i < r.steps.size(); ++i) {
      if (i >= i0) { tt.push_back(r.steps[i].t_s); ee.push_back(x->evals[0].err[i]); }
      const double d = r.steps[i].distance_m;
      if (d >= u.start_m && d <= u.start_m + u.length_m && std::isfinite(x->evals[0].err[i]))
        in_err.push_back(x->evals[0].err[i]);
    }
    const double t0 = i0 < r.steps.size() ? r.steps[i0].t_s : NAN;
    const double rec = tt.empty() ? NAN : TimeToLocalize(tt, ee, 5.0, 10.0) - t0;
    x->unmap_recover_s.push_back(rec);
    const ErrorStats st = ComputeStats(in_err, {});
    fmt::print("  unmapped {:.0f}-{:.0f} m: error inside mean {:.2f} m max {:.2f} m; back on the map at t = {:.1f} s "
               "(error {:.1f} m), under 5 m (held 10 s) after {:.1f} s\n",
               u.start_m, u.start_m + u.length_m, st.mean_m, st.max_m, t0, ee.empty() ? NAN : ee[0], rec);
  }
}

// Fig. 2 (mono): the true scale against each filter's GGD mean +- 3 sd or UGD [a, b].
void PlotFig2(const EvalRun& x, const cv::Scalar* colors) {
  const EvalOptions& opt = x.opt;
  const std::string& out_dir = x.out_dir;
  const ReplayResult& r = x.r;
  const std::vector<FilterEval>& evals = x.evals;
  const std::vector<std::string>& names = x.ef.names;
  const int ugd_index = x.ef.ugd_index;
  const double scale_window_m = x.ef.scale_window_m;
  std::vector<Series> fig2;
  Series tr{"true scale (last 20 m)", {}, {}, cv::Scalar(0, 0, 0), true};
  Series tw{fmt::format("true scale (last {:.0f} m)", scale_window_m), {}, {}, cv::Scalar(120, 120, 120), false, 2};
  for (const auto& s : r.steps) {
    tr.x.push_back(s.distance_m); tr.y.push_back(s.true_scale);
    tw.x.push_back(s.distance_m); tw.y.push_back(s.true_scale_window);
  }
  fig2.push_back(tr);
  fig2.push_back(tw);
  for (size_t i = 0; i < evals.size(); ++i) {
    const bool is_ugd = static_cast<int>(i) == ugd_index;
    Series lo{names[i] + (is_ugd ? " a" : " mean-3sd"), {}, {}, colors[i % 3], false, 1};
    Series hi{names[i] + (is_ugd ? " b" : " mean+3sd"), {}, {}, colors[i % 3], false, 1};
    Series mu{names[i] + " mean", {}, {}, colors[i % 3], false, 2};
    for (const auto& s : r.steps) {
      const FilterOutput& o = s.out[i];
      if (o.state == FilterState::kNotInitialized) continue;
      const double k = is_ugd ? std::sqrt(3.0) : 3.0;
      mu.x.push_back(s.distance_m); mu.y.push_back(o.scale_mean);
      lo.x.push_back(s.distance_m); lo.y.push_back(o.scale_mean - k * o.scale_std);
      hi.x.push_back(s.distance_m); hi.y.push_back(o.scale_mean + k * o.scale_std);
    }
    fig2.push_back(mu); fig2.push_back(lo); fig2.push_back(hi);
  }
  PlotSeries(out_dir + "/fig2_scale.png", fmt::format("Fig. 2: KITTI {} mono scale, GGD (mean +- 3 sd) vs UGD [a, b]", opt.seq),
             "distance travelled [m]", "scale [m per VO unit]", fig2);
}

// The latency the modules add by computing: each filter's step time per frame and each graph
// solve, over the drive (measured in the lockstep run: compute only, no queueing or wake-up).
void PlotComputeTimes(const EvalRun& x, const cv::Scalar* colors) {
  const ReplayResult& r = x.r;
  std::vector<Series> ser;
  for (size_t i = 0; i < x.ef.names.size(); ++i) {
    Series s{x.ef.names[i] + ": filter step", {}, {}, colors[i % 3], true};
    for (const auto& st : r.steps) { s.x.push_back(st.t_s); s.y.push_back(st.step_ms[i]); }
    ser.push_back(s);
  }
  if (!r.smoothed.empty() && !r.steps.empty()) {
    const int64_t t0 = r.steps.front().utime - static_cast<int64_t>(std::llround(r.steps.front().t_s * 1e6));
    Series g{"graph: solve", {}, {}, cv::Scalar(0, 0, 0), true};
    for (const auto& m : r.smoothed) { g.x.push_back((m.utime - t0) * 1e-6); g.y.push_back(m.solve_ms); }
    ser.push_back(g);
  }
  PlotSeries(x.out_dir + "/compute_time.png",
             fmt::format("KITTI {}: compute time per filter step and graph solve (lockstep, 1 core)", x.opt.seq),
             "drive time [s]", "time [ms]", ser);
}

// TUM trajectories (ground truth, VO, every filter) and the PNGs.
void WriteOutputs(const EvalRun& x) {
  const EvalOptions& opt = x.opt;
  const bool mono = x.mono;
  const std::string& out_dir = x.out_dir;
  const ReplayResult& r = x.r;
  const std::vector<FilterEval>& evals = x.evals;
  const std::vector<std::string>& names = x.ef.names;
  const std::vector<double>& vo_err = x.vo_err;
  const map::Map* m = x.m.get();
  std::vector<double> t;
  std::vector<SE2> gt, vop;
  for (const auto& s : r.steps) { t.push_back(s.t_s); gt.push_back(s.gt); vop.push_back(s.vo); }
  WriteTumTrajectory(out_dir + "/gt.tum", t, gt);
  WriteTumTrajectory(out_dir + "/vo.tum", t, vop);
  std::vector<Series> traj, errs;
  double bx0, by0, bres;
  cv::Mat bg = RoadRaster(*m, &bx0, &by0, &bres);
  {
    Series sg{"ground truth", {}, {}, cv::Scalar(0, 160, 0)};
    Series sv{"visual odometry", {}, {}, cv::Scalar(0, 0, 220)};
    for (const auto& s : r.steps) { sg.x.push_back(s.gt.x); sg.y.push_back(s.gt.y); sv.x.push_back(s.vo.x); sv.y.push_back(s.vo.y); }
    Series sp{"place recognition", {}, {}, cv::Scalar(220, 120, 0), true};
    for (const auto& p : r.places) { sp.x.push_back(p.x); sp.y.push_back(p.y); }
    traj = {sg, sv, sp};
    Series ev{"visual odometry", {}, vo_err, cv::Scalar(0, 0, 220)};
    for (const auto& s : r.steps) ev.x.push_back(s.distance_m);
    errs.push_back(ev);
  }
  const cv::Scalar colors[] = {cv::Scalar(200, 0, 200), cv::Scalar(0, 140, 255), cv::Scalar(120, 120, 0)};
  for (size_t i = 0; i < evals.size(); ++i) {
    std::vector<SE2> est;
    std::vector<bool> valid;
    Series st{names[i], {}, {}, colors[i % 3], false, 2};
    Series se{names[i], {}, {}, colors[i % 3]};
    for (const auto& s : r.steps) {
      const FilterOutput& o = s.out[i];
      const bool ok = o.state != FilterState::kNotInitialized;
      est.emplace_back(o.x, o.y, o.heading_rad);
      valid.push_back(ok);
      st.x.push_back(ok ? o.x : NAN);
      st.y.push_back(ok ? o.y : NAN);
      se.x.push_back(s.distance_m);
      se.y.push_back(ok ? std::min(std::hypot(o.x - s.gt.x, o.y - s.gt.y), 100.0) : NAN);
    }
    std::string file = names[i];
    for (char& c : file) if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
    WriteTumTrajectory(out_dir + "/" + file + ".tum", t, est, &valid);
    traj.push_back(st);
    errs.push_back(se);
  }
  if (opt.png) {
    PlotSeries(out_dir + "/trajectories.png", fmt::format("KITTI {} on OSM ({} VO) - roads (c) OpenStreetMap contributors", opt.seq, opt.vo),
               "east [m]", "north [m]", traj, true, &bg, bx0, by0, bres);
    for (auto& s : errs) for (double& v : s.y) v = std::min(v, 100.0);
    PlotSeries(out_dir + "/error_over_distance.png", fmt::format("KITTI {}: position error (clipped at 100 m)", opt.seq),
               "distance travelled [m]", "error [m]", errs);
    if (mono) PlotFig2(x, colors);
    PlotComputeTimes(x, colors);
  }
  fmt::print("  outputs in {}: trajectories.png error_over_distance.png compute_time.png{} *.tum\n", out_dir,
             mono ? " fig2_scale.png" : "");
}

void PrintResultLine(const EvalRun& x) {
  const EvalOptions& opt = x.opt;
  const ReplayResult& r = x.r;
  const std::vector<FilterEval>& evals = x.evals;
  const int ugd_index = x.ef.ugd_index;
  const ScenarioSummary& ss = x.ss;
  const ScenarioParams& fsp = x.fsp;
  const ErrorStats& pr = x.pr;
  const ErrorStats& vo = x.vo;
  const long long n_in_range = x.n_in_range;
  const std::string& pathmap_engine = x.ef.pathmap_engine;
  const double kidnap_recovery_s = x.kidnap_recovery_s;
  const FilterEval& main = evals[0];
  JsonObject j;
  j.Add("seq", opt.seq).Add("vo", opt.vo).Add("mode", x.mode).Add("filter", main.name);
  j.Add("config", x.config_file).Add("realtime_factor", x.drive_s / x.run.wall_s).Add("lockstep_wall_s", x.run.wall_s);
  j.Add("drive_s", x.drive_s).Add("record", x.run.record_path);
  j.Add("smoothed_mean_m", x.smoothed.mean_m).Add("smoothed_max_m", x.smoothed.max_m);
  j.Add("mean_m", main.integrated.mean_m).Add("median_m", main.integrated.median_m).Add("max_m", main.integrated.max_m);
  j.Add("rmse_m", main.integrated.rmse_m);
  j.Add("heading_mean_deg", main.integrated.heading_mean_deg);
  j.Add("reinits", main.reinits).Add("time_to_localize_s", main.ttl_s).Add("first_ok_error_m", main.first_ok_error_m);
  j.Add("on_road_mean_m", main.on_road.mean_m).Add("all_after_init_mean_m", main.all_after_init.mean_m);
  j.Add("all_after_init_max_m", main.all_after_init.max_m);
  j.Add("vo_mean_m", vo.mean_m).Add("vo_max_m", vo.max_m).Add("pr_mean_m", pr.mean_m).Add("pr_median_m", pr.median_m);
  j.Add("step_p50_ms", main.step_p50_ms).Add("steps", static_cast<long long>(r.steps.size()));
  j.Add("step_p99_ms", main.step_p99_ms).AddBool("localized", std::isfinite(main.ttl_s)).Add("capture_s", main.capture_s);
  j.Add("wrong_ok_s", main.wrong_ok_s);
  if (!x.unmap.empty()) {
    double worst = 0;
    for (double v : x.unmap_recover_s) worst = std::isfinite(v) && std::isfinite(worst) ? std::max(worst, v) : NAN;
    j.Add("unmap_recover_s", worst).Add("unmap_driven_m", x.unmap_summary.driven_m);
    j.Add("unmap_stretches", static_cast<long long>(x.unmap.size()));
  }
  if (ss.frames > 0) j.Add("vo_t_rel_pct", ss.vo_t_rel_pct).Add("vo_r_rel_deg_per_m", ss.vo_r_rel_deg_per_m);
  j.Add("in_range_mean_m", main.in_range.mean_m).Add("in_range_frames", n_in_range);
  j.Add("features", fsp.features_csv.empty() ? std::string("osm") : fsp.features_csv);
  j.AddBool("features_simulated", fsp.features_simulated);
  if (x.mode != "road") j.Add("pathmap_engine", pathmap_engine);
  for (size_t i = 1; i < evals.size(); ++i) {
    const std::string k = static_cast<int>(i) == ugd_index ? "ugd" : "pathmap";
    j.Add(k + "_in_range_mean_m", evals[i].in_range.mean_m);
    j.Add(k + "_mean_m", evals[i].integrated.mean_m).Add(k + "_median_m", evals[i].integrated.median_m);
    j.Add(k + "_max_m", evals[i].integrated.max_m).Add(k + "_time_to_localize_s", evals[i].ttl_s);
    if (std::isfinite(evals[i].scale_cover)) {
      j.Add(k + "_scale_coverage", evals[i].scale_cover);
      j.Add(k + "_scale_coverage_window", evals[i].scale_cover_window);
    }
  }
  if (std::isfinite(main.scale_cover)) {
    j.Add("ggd_scale_coverage_3sigma", main.scale_cover);
    j.Add("ggd_scale_coverage_3sigma_window", main.scale_cover_window);
  }
  if (ss.kidnap_frame > 0) j.Add("kidnap_jump_m", ss.kidnap_jump_m).Add("kidnap_recovery_s", kidnap_recovery_s);
  PrintResult(j);
}

// --init-pose SIGMA: the drive's first true pose, displaced by one draw of N(0, SIGMA^2) per axis
// and N(0, heading_sigma^2) (seeded by --seed), given to the filters with that uncertainty.
void SetInitPose(const EvalOptions& opt, const Drive& drive, EvalConfigRequest* q) {
  const SE2& T = drive.T_map_body.front();
  std::mt19937_64 rng(opt.scenario.seed ^ 0x5bd1e995ULL);
  std::normal_distribution<double> n01(0.0, 1.0);
  const double hs = opt.init_heading_sigma_deg >= 0 ? opt.init_heading_sigma_deg : (opt.init_pose_sigma_m > 0 ? 2.0 : 0.0);
  q->init_pose = true;
  q->init_x = T.x + opt.init_pose_sigma_m * n01(rng);
  q->init_y = T.y + opt.init_pose_sigma_m * n01(rng);
  q->init_heading_deg = T.theta * 180.0 / M_PI + hs * n01(rng);
  q->init_sigma_m = opt.init_pose_sigma_m;
  q->init_heading_sigma_deg = hs;
  fmt::print("  start pose: ({:.2f}, {:.2f}) m, {:.1f} deg; the truth plus N(0, {:.2f} m), N(0, {:.1f} deg)\n", q->init_x,
             q->init_y, q->init_heading_deg, opt.init_pose_sigma_m, hs);
}

void RunEval(const EvalOptions& opt, int* exit_code) {
  EvalRun x;
  x.opt = opt;
  x.mono = opt.vo == "mono";
  x.out_dir = opt.out.empty() ? fmt::format("eval_{}_{}", opt.seq, opt.vo) : opt.out;
  fs::create_directories(x.out_dir);
  if (!opt.mode.empty() && opt.mode != "road" && opt.mode != "pathmap" && opt.mode != "both")
    throw Error("--mode '" + opt.mode + "': expected road, pathmap or both");
  const DrivePaths paths = DrivePathsFor(opt.data, opt.seq);
  x.m = LoadMapCached(paths.osm);
  const Drive drive = LoadDrive(opt.data, opt.seq, *x.m);
  std::string osm = paths.osm;
  if (!opt.unmap.empty()) {
    // The filter (and the graph) load the cut extract; the scenario labels its place matches
    // on-road from the cut map, as a place database built on that map would.
    x.unmap = ParseUnmap(opt.unmap);
    x.unmap_summary = WriteUnmappedOsm(paths.osm, *x.m, drive, x.unmap, opt.unmap_radius_m,
                                       x.out_dir + fmt::format("/unmapped_{}.osm", opt.seq));
    osm = x.unmap_summary.osm_path;
    auto cut = LoadMapCached(osm);
    const Eigen::Vector2d probe = drive.T_map_body.front().translation();
    if ((cut->projection().Forward(x.m->projection().Reverse(probe)) - probe).norm() > 1e-3)
      throw Error(osm + ": the cut extract's map frame differs from " + paths.osm + "'s");
    x.m = cut;
    fmt::print("  unmapped: {} stretch(es), {:.0f} m of the drive; {} highway ways cut within {:.0f} m of the path -> {}\n",
               x.unmap.size(), x.unmap_summary.driven_m, x.unmap_summary.ways_cut, opt.unmap_radius_m, osm);
  }

  // ---- the setup's config (checked before the scenario is generated) ----
  EvalConfigRequest q;
  q.config_path = opt.config.empty() ? DefaultEvalConfig(opt.mode) : opt.config;
  q.mode = opt.mode;
  q.osm = osm;
  q.features_csv = opt.scenario.features_csv;
  q.seed = opt.scenario.seed;
  q.mono = x.mono;
  q.ugd = opt.ugd;
  q.params = opt.params;
  if (opt.init_pose_sigma_m >= 0) SetInitPose(opt, drive, &q);
  const EvalConfig ec = BuildEvalConfig(q);
  x.config_file = q.config_path;
  x.ef.names = ec.instances.labels;
  x.ef.ugd_index = ec.instances.ugd_index;
  x.ef.pathmap_engine = ec.pathmap_engine;
  x.ef.scale_window_m = ec.scale_window_m;
  // ---- generate ----
  x.log_path = opt.log;
  if (x.log_path.empty()) {
    ScenarioParams sp = opt.scenario;
    sp.mono = x.mono;
    x.log_path = x.out_dir + fmt::format("/scenario_{}_{}.lcmlog", opt.seq, opt.vo);
    x.ss = GenerateScenario(drive, *x.m, sp, x.log_path);
  }
  // ---- the setup's modules in lockstep, recorded ----
  x.run = RunModules(ec, x.log_path, x.out_dir + fmt::format("/run_{}_{}.lcm", opt.seq, opt.vo));
  if (!x.run.problem.empty()) fmt::print(stderr, "warning: {}: {}\n", x.log_path, x.run.problem);
  // ---- score the recording ----
  x.r = ReadRecording(x.run.record_path, ec.instances.channels, x.ef.names, x.ef.scale_window_m);
  if (x.r.steps.empty()) throw Error(x.log_path + ": no VO_DELTA messages in the log");
  x.drive_s = x.r.steps.back().t_s;
  x.mode = opt.mode.empty() ? ec.instances.filters[0] : opt.mode;
  // ---- evaluate, outputs, RESULT ----
  EvaluateRun(&x);
  PrintTable(x);
  x.kidnap_recovery_s = KidnapRecovery(x);
  UnmapRecovery(&x);
  WriteOutputs(x);
  PrintResultLine(x);
  *exit_code = 0;
}

}  // namespace

void RegisterEvalCli(cli::Cli& cli) {
  auto* cmd = cli.root->add_subcommand(
      "eval",
      "Generate a scenario from a real KITTI drive, run the setup's modules on it in lockstep through the\n"
      "runtime (as `maploc run --config F --replay LOG --lockstep --record OUT`, in-process), record the run and\n"
      "score the recording: paper A Table 1, heading error, time to localize, re-inits, PNGs, TUM trajectories.\n"
      "Modules whose every output channel is in the scenario log (vo: VO_DELTA, placerec: PLACE_MATCH) do not\n"
      "run: the log plays their part. eval sets each mcl instance's osm and seed (and paper B's features_csv,\n"
      "the graph's osm and features_csv) to the drive's; mono adds the UGD baseline as a second mcl instance\n"
      "(mcl_ugd, POSE_MCL_UGD), --mode both the other filter (mcl_pathmap / mcl_road, POSE_MCL_PATHMAP / _ROAD).\n"
      "Run it from the project root (the configs' paths are relative to it).\n"
      "Example: maploc eval --seq 00 --out /tmp/eval00\n"
      "Example: maploc eval --seq 07 --vo mono --out /tmp/eval07m   (adds the UGD baseline and Fig. 2)\n"
      "Example: maploc eval --seq 07 --config config/pathmap.yaml --features data/sim_features/07.csv\n"
      "Example: maploc eval --seq 07 --mode both --param modules.mcl_pathmap.pathmap.route.lane_offset_m=1.75");
  auto o = std::make_shared<EvalOptions>();
  o->data = DefaultDataDir(MAPLOC_SOURCE_DIR);
  cmd->add_option("--data", o->data, "Data folder with the layout of ../shared/data");
  cmd->add_option("--seq", o->seq, "KITTI odometry sequence (00, 05, 07, 09, ...)");
  cmd->add_option("--config", o->config,
                  "Setup config (default: config/kitti_stereo.yaml; config/pathmap.yaml with --mode pathmap or both)");
  cmd->add_option("--mode", o->mode,
                  "road | pathmap | both (default: the config's mcl filter; both adds the other filter)");
  cmd->add_option("--out", o->out, "Output folder (default eval_<seq>_<vo>)");
  cmd->add_option("--log", o->log, "Replay this scenario log instead of generating one");
  cmd->add_option("--param", o->params,
                  "Config override PATH=VALUE with the config's dotted path, as `maploc run --param`\n"
                  "(modules.mcl.road.num_particles=500; a key of the main mcl also goes to the UGD baseline);\n"
                  "short form road.KEY=V / pathmap.KEY=V: every mcl instance running that filter (repeatable)");
  cmd->add_flag("!--no-ugd", o->ugd, "Mono: do not run the UGD baseline");
  cmd->add_flag("!--no-png", o->png, "Skip the PNGs");
  cmd->add_option("--init-pose", o->init_pose_sigma_m,
                  "Start every filter from the drive's first true pose displaced by N(0, SIGMA^2) per axis [m]\n"
                  "(0 = exact), with that uncertainty (modules.<mcl>.init_pose); place matches and GNSS then only correct")
      ->check(cli::NonNegative());
  cmd->add_option("--init-heading-sigma", o->init_heading_sigma_deg,
                  "--init-pose: heading noise and uncertainty [deg] (default 2, or 0 with an exact pose)")
      ->check(cli::NonNegative());
  AddScenarioOptions(cmd, &o->scenario, &o->vo);
  cmd->add_option("--unmap", o->unmap,
                  "Remove the map's roads along the drive from metre M of the ground-truth path for LEN metres\n"
                  "(M,LEN; repeatable): the filter, the graph and the place database's on-road labels get the cut\n"
                  "extract (written to the output folder as unmapped_<seq>.osm); RESULT adds unmap_recover_s");
  cmd->add_option("--unmap-radius", o->unmap_radius_m,
                  "--unmap: road points within this distance of the stretch's path are removed [m]")
      ->check(cli::Positive());
  cmd->callback([&cli, o] { RunEval(*o, &cli.exit_code); });
}

}  // namespace maploc::mcl
