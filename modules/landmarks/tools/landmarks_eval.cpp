#include "landmarks_eval.hpp"
#include "obs_convert.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <Eigen/LU>

#include "maploc/common/error.hpp"
#include "maploc/common/odometry_msg.hpp"
#include "maploc/common/result.hpp"
#include "maploc/common/time.hpp"
#include "maploc/config_t.hpp"
#include "maploc/ground_truth_t.hpp"
#include "maploc/runtime/log_dispatch.hpp"

namespace maploc::landmarks {

std::vector<TruthFeature> ReadTruthFeatures(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the features CSV");
  std::string line;
  if (!std::getline(in, line)) throw Error(path + ": empty file, expected a header with x_m,y_m[,class_id]");
  std::vector<std::string> cols;
  {
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cols.push_back(c);
  }
  int ix = -1, iy = -1, ic = -1;
  for (size_t i = 0; i < cols.size(); ++i) {
    if (cols[i] == "x_m") ix = static_cast<int>(i);
    if (cols[i] == "y_m") iy = static_cast<int>(i);
    if (cols[i] == "class_id") ic = static_cast<int>(i);
  }
  if (ix < 0 || iy < 0) throw Error(path + ":1: header must name columns x_m and y_m (got '" + line + "')");
  std::vector<TruthFeature> out;
  for (int lineno = 2; std::getline(in, line); ++lineno) {
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
    auto num = [&](int i, const char* name) {
      if (i >= static_cast<int>(f.size()))
        throw Error(path + ":" + std::to_string(lineno) + ": missing column " + name);
      char* end = nullptr;
      const double v = std::strtod(f[i].c_str(), &end);
      if (end == f[i].c_str() || *end != '\0' || !std::isfinite(v))
        throw Error(path + ":" + std::to_string(lineno) + ": column " + name + ": expected a finite number, got '" +
                    f[i] + "'");
      return v;
    };
    TruthFeature t;
    t.p_map = {num(ix, "x_m"), num(iy, "y_m")};
    if (ic >= 0) t.class_id = static_cast<int>(num(ic, "class_id"));
    out.push_back(t);
  }
  return out;
}

EvalResult EvaluateLog(const EvalOptions& opt, const NodeParams& params, const std::vector<TruthFeature>& features) {
  Tracker tracker(params.tracker);
  OdometryBuffer odometry(params.odometry);
  std::map<int64_t, SE2> truth;
  std::deque<ObservationSet> pending;
  EvalResult res;
  std::vector<double> step_us;
  int64_t n_vo = 0, n_gt = 0, n_obs = 0;
  double sum_confirmed = 0, se = 0, nees_sum = 0;
  int64_t n_matched = 0, n_conf_samples = 0, n_nees99 = 0, recall_hits = 0, recall_samples = 0;
  std::set<int32_t> true_ids, all_ids;
  std::vector<int64_t> in_range_since(features.size(), -1);
  std::vector<int> near;  // features near the vehicle this scan
  double detection_range = opt.detection_range_m > 0.0 ? opt.detection_range_m : params.tracker.max_range_m;

  auto process = [&](const ObservationSet& obs) {
    ++res.scans;
    res.detections += static_cast<int64_t>(obs.detections.size());
    MotionInput motion;
    if (!odometry.MotionAt(obs.utime, &motion)) return;
    Stopwatch sw;
    tracker.Step(obs, motion);
    step_us.push_back(sw.ElapsedUs());
    const auto it = truth.find(obs.utime);
    if (it == truth.end()) {
      ++res.scans_no_truth;
      return;
    }
    const SE2& T_true = it->second;
    const SE2& T_odom = motion.T_odom_body;
    // The odometry frame seen from the truth: where feature f would be in the odometry frame if
    // the current odometry pose were exact (errors relative to the vehicle, as the tracker sees).
    const SE2 T_odom_map = T_odom * T_true.Inverse();
    near.clear();
    const double reach = params.tracker.delete_range_m + opt.match_radius_m;  // tracks live this far
    for (size_t k = 0; k < features.size(); ++k) {
      if ((features[k].p_map - T_true.translation()).norm() <= reach) near.push_back(static_cast<int>(k));
    }
    std::vector<char> covered(near.size(), 0);
    int confirmed = 0;
    for (const Track& t : tracker.tracks()) {
      if (!t.confirmed) continue;
      ++confirmed;
      ++n_conf_samples;
      all_ids.insert(t.id);
      int best = -1;
      double best_d = opt.match_radius_m;
      for (size_t j = 0; j < near.size(); ++j) {
        const Eigen::Vector2d f_odom = T_odom_map * features[near[j]].p_map;
        const double d = (f_odom - t.p_odom).norm();
        if (d < opt.match_radius_m) covered[j] = 1;
        if (d < best_d) best_d = d, best = static_cast<int>(j);
      }
      if (best < 0) continue;
      const Eigen::Vector2d e = t.p_odom - T_odom_map * features[near[best]].p_map;
      const double nees = e.dot(t.cov_odom.inverse() * e);
      ++n_matched;
      se += e.squaredNorm();
      nees_sum += nees;
      n_nees99 += nees < 9.21 ? 1 : 0;
      true_ids.insert(t.id);
    }
    sum_confirmed += confirmed;
    for (size_t j = 0; j < near.size(); ++j) {
      const int k = near[j];
      const double r = (features[k].p_map - T_true.translation()).norm();
      // Recall counts what the DETECTOR can see: the tracker's max_range_m (40 m default) is
      // wider than `maploc scenario`'s 30 m, and features 30-40 m away, never detected, were
      // counted as tracker misses (recall 0.80 instead of 1.00 on the seq 07 sim features).
      if (r > std::min(params.tracker.max_range_m, detection_range) || r < params.tracker.min_range_m) {
        in_range_since[k] = -1;
        continue;
      }
      if (in_range_since[k] < 0) in_range_since[k] = obs.utime;
      if (obs.utime - in_range_since[k] < static_cast<int64_t>(opt.recall_after_s * 1e6)) continue;
      ++recall_samples;
      recall_hits += covered[j];
    }
  };

  // As the node: an observation waits for the VO covering its time (or for a newer one). Only a
  // VO or an observation can release one, so this runs after those two.
  auto release = [&] {
    while (!pending.empty() && ((!odometry.empty() && odometry.newest_utime() >= pending.front().utime) ||
                                pending.size() > static_cast<size_t>(params.obs_queue))) {
      process(pending.front());
      pending.pop_front();
    }
  };
  runtime::LogDispatch log;
  if (opt.detection_range_m <= 0.0) {
    log.On<config_t>("CONFIG", [&](const config_t& c) {
      const auto at = c.yaml.find("lm_range_m:");
      if (at != std::string::npos) {
        const double v = std::strtod(c.yaml.c_str() + at + 11, nullptr);
        if (v > 0.0 && std::isfinite(v)) detection_range = v;
      }
    });
  }
  log.On<vo_delta_t>(params.vo_channel, [&](const vo_delta_t& m) {
    ++n_vo;
    odometry.Add(OdometryFromMsg(m));
    release();
  });
  log.On<ground_truth_t>("GROUND_TRUTH", [&](const ground_truth_t& m) {
    if (!m.has_map_pose) return;
    ++n_gt;
    truth[m.utime] = SE2(m.x, m.y, m.heading_rad);
  });
  log.On<landmark_obs_t>(params.obs_channel, [&](const landmark_obs_t& m) {
    ++n_obs;
    ObservationSet o;
    o.utime = m.utime;
    for (int i = 0; i < m.num; ++i) o.detections.push_back(DetectionFromObs(m, i));
    pending.push_back(std::move(o));
    release();
  });
  const runtime::LogDispatchStats read = log.Run(opt.log_path);  // throws naming the log: not an LCM log
  // A damaged log is still scored on what it holds; say what was lost first.
  if (!read.clean()) std::fprintf(stderr, "warning: %s\n", read.Summary().c_str());
  while (!pending.empty()) {
    process(pending.front());
    pending.pop_front();
  }
  if (n_obs == 0 || n_vo == 0 || n_gt == 0)
    throw Error(opt.log_path + ": need " + params.obs_channel + ", " + params.vo_channel +
                " and GROUND_TRUTH (with map poses); found " + std::to_string(n_obs) + ", " + std::to_string(n_vo) +
                " and " + std::to_string(n_gt) + " messages");
  const double scans_eval = static_cast<double>(std::max<int64_t>(1, res.scans - res.scans_no_truth));
  res.mean_confirmed = sum_confirmed / scans_eval;
  res.precision = n_conf_samples > 0 ? static_cast<double>(n_matched) / n_conf_samples : NAN;
  res.detection_range_m = std::min(params.tracker.max_range_m, detection_range);
  res.recall = recall_samples > 0 ? static_cast<double>(recall_hits) / recall_samples : NAN;
  res.rmse_m = n_matched > 0 ? std::sqrt(se / n_matched) : NAN;
  res.mean_nees = n_matched > 0 ? nees_sum / n_matched : NAN;
  res.frac_nees_99 = n_matched > 0 ? static_cast<double>(n_nees99) / n_matched : NAN;
  res.distinct_true = static_cast<int>(true_ids.size());
  res.distinct_false = static_cast<int>(all_ids.size() - true_ids.size());
  res.step_p50_us = Percentile(step_us, 50);
  res.step_p99_us = Percentile(step_us, 99);
  res.step_max_us = Percentile(step_us, 100);
  res.counters = tracker.counters();
  res.odometry = odometry.counters();
  return res;
}

}  // namespace maploc::landmarks
