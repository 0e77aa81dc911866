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

namespace {

/// The tracker run over a log as the node runs it, and its score against the truth.
class LogScorer {
 public:
  LogScorer(const EvalOptions& opt, const NodeParams& params, const std::vector<TruthFeature>& features)
      : opt_(opt), params_(params), features_(features), tracker_(params.tracker), odometry_(params.odometry),
        in_range_since_(features.size(), -1),
        detection_range_(opt.detection_range_m > 0.0 ? opt.detection_range_m : params.tracker.max_range_m) {}

  void SetDetectionRange(double r) { detection_range_ = r; }
  void AddVo(const vo_delta_t& m) {
    ++n_vo_;
    odometry_.Add(OdometryFromMsg(m));
    Release();
  }
  void AddTruth(const ground_truth_t& m) {
    if (!m.has_map_pose) return;
    ++n_gt_;
    truth_[m.utime] = SE2(m.x, m.y, m.heading_rad);
  }
  void AddObs(const landmark_obs_t& m) {
    ++n_obs_;
    ObservationSet o;
    o.utime = m.utime;
    for (int i = 0; i < m.num; ++i) o.detections.push_back(DetectionFromObs(m, i));
    pending_.push_back(std::move(o));
    Release();
  }
  /// The observations still waiting, then the result.
  EvalResult Finish() {
    while (!pending_.empty()) {
      Process(pending_.front());
      pending_.pop_front();
    }
    if (n_obs_ == 0 || n_vo_ == 0 || n_gt_ == 0)
      throw Error(opt_.log_path + ": need " + params_.obs_channel + ", " + params_.vo_channel +
                  " and GROUND_TRUTH (with map poses); found " + std::to_string(n_obs_) + ", " +
                  std::to_string(n_vo_) + " and " + std::to_string(n_gt_) + " messages");
    EvalResult& res = res_;
    const double scans_eval = static_cast<double>(std::max<int64_t>(1, res.scans - res.scans_no_truth));
    res.mean_confirmed = sum_confirmed_ / scans_eval;
    res.precision = n_conf_samples_ > 0 ? static_cast<double>(n_matched_) / n_conf_samples_ : NAN;
    res.detection_range_m = std::min(params_.tracker.max_range_m, detection_range_);
    res.recall = recall_samples_ > 0 ? static_cast<double>(recall_hits_) / recall_samples_ : NAN;
    res.rmse_m = n_matched_ > 0 ? std::sqrt(se_ / n_matched_) : NAN;
    res.mean_nees = n_matched_ > 0 ? nees_sum_ / n_matched_ : NAN;
    res.frac_nees_99 = n_matched_ > 0 ? static_cast<double>(n_nees99_) / n_matched_ : NAN;
    res.distinct_true = static_cast<int>(true_ids_.size());
    res.distinct_false = static_cast<int>(all_ids_.size() - true_ids_.size());
    res.step_p50_us = Percentile(step_us_, 50);
    res.step_p99_us = Percentile(step_us_, 99);
    res.step_max_us = Percentile(step_us_, 100);
    res.counters = tracker_.counters();
    res.odometry = odometry_.counters();
    return res;
  }

 private:
  // As the node: an observation waits for the VO covering its time (or for a newer one). Only a
  // VO or an observation can release one, so this runs after those two.
  void Release() {
    while (!pending_.empty() && ((!odometry_.empty() && odometry_.newest_utime() >= pending_.front().utime) ||
                                 pending_.size() > static_cast<size_t>(params_.obs_queue))) {
      Process(pending_.front());
      pending_.pop_front();
    }
  }

  void Process(const ObservationSet& obs) {
    ++res_.scans;
    res_.detections += static_cast<int64_t>(obs.detections.size());
    MotionInput motion;
    if (!odometry_.MotionAt(obs.utime, &motion)) return;
    Stopwatch sw;
    tracker_.Step(obs, motion);
    step_us_.push_back(sw.ElapsedUs());
    const auto it = truth_.find(obs.utime);
    if (it == truth_.end()) {
      ++res_.scans_no_truth;
      return;
    }
    const SE2& T_true = it->second;
    const SE2& T_odom = motion.T_odom_body;
    // The odometry frame seen from the truth: where feature f would be in the odometry frame if
    // the current odometry pose were exact (errors relative to the vehicle, as the tracker sees).
    const SE2 T_odom_map = T_odom * T_true.Inverse();
    near_.clear();
    const double reach = params_.tracker.delete_range_m + opt_.match_radius_m;  // tracks live this far
    for (size_t k = 0; k < features_.size(); ++k) {
      if ((features_[k].p_map - T_true.translation()).norm() <= reach) near_.push_back(static_cast<int>(k));
    }
    std::vector<char> covered(near_.size(), 0);
    ScoreTracks(T_odom_map, &covered);
    ScoreRecall(obs.utime, T_true, covered);
  }

  /// Each confirmed track against the nearest true feature; marks the features it covers.
  void ScoreTracks(const SE2& T_odom_map, std::vector<char>* covered) {
    int confirmed = 0;
    for (const Track& t : tracker_.tracks()) {
      if (!t.confirmed) continue;
      ++confirmed;
      ++n_conf_samples_;
      all_ids_.insert(t.id);
      int best = -1;
      double best_d = opt_.match_radius_m;
      for (size_t j = 0; j < near_.size(); ++j) {
        const Eigen::Vector2d f_odom = T_odom_map * features_[near_[j]].p_map;
        const double d = (f_odom - t.p_odom).norm();
        if (d < opt_.match_radius_m) (*covered)[j] = 1;
        if (d < best_d) best_d = d, best = static_cast<int>(j);
      }
      if (best < 0) continue;
      const Eigen::Vector2d e = t.p_odom - T_odom_map * features_[near_[best]].p_map;
      const double nees = e.dot(t.cov_odom.inverse() * e);
      ++n_matched_;
      se_ += e.squaredNorm();
      nees_sum_ += nees;
      n_nees99_ += nees < 9.21 ? 1 : 0;
      true_ids_.insert(t.id);
    }
    sum_confirmed_ += confirmed;
  }

  /// Features the detector can see, in range for recall_after_s: covered by a track or missed.
  void ScoreRecall(int64_t utime, const SE2& T_true, const std::vector<char>& covered) {
    for (size_t j = 0; j < near_.size(); ++j) {
      const int k = near_[j];
      const double r = (features_[k].p_map - T_true.translation()).norm();
      // Recall counts what the DETECTOR can see: the tracker's max_range_m (40 m default) is
      // wider than `maploc scenario`'s 30 m, and features 30-40 m away, never detected, were
      // counted as tracker misses (recall 0.80 instead of 1.00 on the seq 07 sim features).
      if (r > std::min(params_.tracker.max_range_m, detection_range_) || r < params_.tracker.min_range_m) {
        in_range_since_[k] = -1;
        continue;
      }
      if (in_range_since_[k] < 0) in_range_since_[k] = utime;
      if (utime - in_range_since_[k] < static_cast<int64_t>(opt_.recall_after_s * 1e6)) continue;
      ++recall_samples_;
      recall_hits_ += covered[j];
    }
  }

  const EvalOptions& opt_;
  const NodeParams& params_;
  const std::vector<TruthFeature>& features_;
  Tracker tracker_;
  OdometryBuffer odometry_;
  std::map<int64_t, SE2> truth_;
  std::deque<ObservationSet> pending_;
  EvalResult res_;
  std::vector<double> step_us_;
  int64_t n_vo_ = 0, n_gt_ = 0, n_obs_ = 0;
  double sum_confirmed_ = 0, se_ = 0, nees_sum_ = 0;
  int64_t n_matched_ = 0, n_conf_samples_ = 0, n_nees99_ = 0, recall_hits_ = 0, recall_samples_ = 0;
  std::set<int32_t> true_ids_, all_ids_;
  std::vector<int64_t> in_range_since_;
  std::vector<int> near_;  // features near the vehicle this scan
  double detection_range_;
};

}  // namespace

EvalResult EvaluateLog(const EvalOptions& opt, const NodeParams& params, const std::vector<TruthFeature>& features) {
  LogScorer scorer(opt, params, features);
  runtime::LogDispatch log;
  if (opt.detection_range_m <= 0.0) {
    log.On<config_t>("CONFIG", [&](const config_t& c) {
      const auto at = c.yaml.find("lm_range_m:");
      if (at != std::string::npos) {
        const double v = std::strtod(c.yaml.c_str() + at + 11, nullptr);
        if (v > 0.0 && std::isfinite(v)) scorer.SetDetectionRange(v);
      }
    });
  }
  log.On<vo_delta_t>(params.vo_channel, [&](const vo_delta_t& m) { scorer.AddVo(m); });
  log.On<ground_truth_t>("GROUND_TRUTH", [&](const ground_truth_t& m) { scorer.AddTruth(m); });
  log.On<landmark_obs_t>(params.obs_channel, [&](const landmark_obs_t& m) { scorer.AddObs(m); });
  const runtime::LogDispatchStats read = log.Run(opt.log_path);  // throws naming the log: not an LCM log
  // A damaged log is still scored on what it holds; say what was lost first.
  if (!read.clean()) std::fprintf(stderr, "warning: %s\n", read.Summary().c_str());
  return scorer.Finish();
}

}  // namespace maploc::landmarks
