#include "replay.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <fstream>
#include <map>

#include <fmt/format.h>

#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"
#include "maploc/common/time.hpp"
#include "maploc/config_t.hpp"
#include "maploc/ground_truth_t.hpp"
#include "maploc/landmark_obs_t.hpp"
#include "maploc/place_match_t.hpp"
#include "maploc/pose_mcl_t.hpp"
#include "maploc/pose_smoothed_t.hpp"
#include "maploc/runtime/log_dispatch.hpp"
#include "maploc/vo_delta_t.hpp"
#include "maploc/common/odometry_msg.hpp"
#include "msg_convert.hpp"

namespace maploc::mcl {
namespace {

// Sum of a / sum of b over the trailing pairs whose a sums to at most `length` (at least one).
class TrailingRatio {
 public:
  explicit TrailingRatio(double length) : length_(length) {}
  void Add(double a, double b) {
    pairs_.push_back({a, b});
    sum_a_ += a;
    sum_b_ += b;
    while (pairs_.size() > 1 && sum_a_ > length_) {
      sum_a_ -= pairs_.front().first;
      sum_b_ -= pairs_.front().second;
      pairs_.pop_front();
    }
  }
  bool Ready(double min_a) const { return sum_b_ > 0 && sum_a_ > min_a; }
  double Ratio() const { return sum_a_ / sum_b_; }

 private:
  double length_;
  std::deque<std::pair<double, double>> pairs_;
  double sum_a_ = 0, sum_b_ = 0;
};

}  // namespace

namespace {

// The evaluator's per-frame records from the scenario's channels (GROUND_TRUTH, PLACE_MATCH,
// VO_DELTA): the truth, the VO dead reckoning from the true start and the true mono scale. The
// caller fills StepRecord::out per VO frame.
class StepBuilder {
 public:
  StepBuilder(ReplayResult* res, double scale_window_m) : res_(res), window_(scale_window_m) {}

  void Attach(runtime::LogDispatch* log) {
    // Times are relative to the log's first event, whatever its channel.
    log->OnAny([this](const runtime::LogEvent& ev) {
      if (t0_ < 0) t0_ = ev.timestamp_us;
    });
    log->On<config_t>("CONFIG", [this](const config_t& c) {
      if (res_->config_yaml.empty()) res_->config_yaml = c.yaml;
    });
    log->On<ground_truth_t>("GROUND_TRUTH", [this](const ground_truth_t& m) { OnGroundTruth(m); });
  }

  void OnGroundTruth(const ground_truth_t& m) {
    gt_ = m;
    const SE2 g(gt_.x, gt_.y, gt_.heading_rad);
    if (have_last_gt_) {
      const double step = (g.translation() - last_gt_.translation()).norm();
      if (step < 20.0) distance_ += step;  // a kidnapping jump is not driven distance
    }
    last_gt_ = g;
    have_last_gt_ = have_gt_ = true;
    if (!vo_started_) { vo_pose_ = g; vo_started_ = true; }
  }

  void OnPlace(const place_match_t& p) {
    PlaceRecord pr;
    pr.t_s = (p.utime - t0_) * 1e-6;
    pr.x = p.x;
    pr.y = p.y;
    pr.err_m = have_gt_ ? std::hypot(p.x - gt_.x, p.y - gt_.y) : NAN;
    res_->places.push_back(pr);
  }

  StepRecord& OnVo(const vo_delta_t& v) {
    if (first_ground_scale_ < 0) first_ground_scale_ = v.kind == vo_delta_t::KIND_MONO && v.ground_scale > 0 ? v.ground_scale : 1.0;
    const double s0 = first_ground_scale_;
    vo_pose_ = vo_pose_ * SE2(v.dx * s0, v.dy * s0, v.dheading);
    // Mono true scale: GT distance / raw VO distance over the last 20 m and over the window.
    if (v.kind == vo_delta_t::KIND_MONO && !res_->steps.empty() && have_gt_) {
      const double g = std::hypot(gt_.x - res_->steps.back().gt.x, gt_.y - res_->steps.back().gt.y);
      const double r = std::hypot(v.dx, v.dy);
      if (g < 20.0) {  // a kidnapping jump is no VO step
        local_.Add(g, r);
        window_.Add(g, r);
        if (local_.Ready(5.0)) true_scale_ = local_.Ratio();
        if (window_.Ready(5.0)) true_scale_window_ = window_.Ratio();
      }
    }
    StepRecord rec;
    rec.utime = v.utime;
    rec.t_s = (v.utime - t0_) * 1e-6;
    rec.distance_m = distance_;
    rec.gt = SE2(gt_.x, gt_.y, gt_.heading_rad);
    rec.vo = vo_pose_;
    rec.true_scale = true_scale_;
    rec.true_scale_window = true_scale_window_;
    res_->steps.push_back(std::move(rec));
    return res_->steps.back();
  }

 private:
  ReplayResult* res_;
  ground_truth_t gt_{};
  bool have_gt_ = false, vo_started_ = false, have_last_gt_ = false;
  int64_t t0_ = -1;
  SE2 vo_pose_, last_gt_;
  double distance_ = 0, first_ground_scale_ = -1;
  TrailingRatio local_{20.0}, window_;
  double true_scale_ = NAN, true_scale_window_ = NAN;  // NaN until 5 m of VO are in
};

void FinishRead(const runtime::LogDispatchStats& stats, ReplayResult* res) {
  res->log = stats;
  res->decode_errors = res->log.total_decode_errors();
  // A damaged log still replays what it holds; say so before the numbers are read as a full run.
  if (!res->log.clean()) fmt::print(stderr, "warning: {}\n", res->log.Summary());
}

}  // namespace

ReplayResult ReplayLog(const std::string& log_path, std::vector<LocalizationFilter*> filters,
                       const std::vector<std::string>& names, double scale_window_m) {
  ReplayResult res;
  res.filter_names = names;
  FilterInput pending;
  StepBuilder steps(&res, scale_window_m);
  runtime::LogDispatch log;
  steps.Attach(&log);
  log.On<place_match_t>("PLACE_MATCH", [&](const place_match_t& p) {
    pending.has_place = true;
    pending.place = ToPlaceMatch(p);
    steps.OnPlace(p);
  });
  log.On<landmark_obs_t>("LANDMARK_OBS", [&](const landmark_obs_t& lo) {
    pending.has_landmarks = true;
    pending.landmarks.clear();
    for (int i = 0; i < lo.num; ++i) {
      LandmarkObservation o;
      o.x_body = lo.x[i];
      o.y_body = lo.y[i];
      o.cov << lo.cov[i][0], lo.cov[i][1], lo.cov[i][1], lo.cov[i][2];
      o.class_id = lo.class_id[i];
      o.width_m = lo.width[i];
      o.height_m = lo.height[i];
      pending.landmarks.push_back(o);
    }
  });
  log.On<vo_delta_t>("VO_DELTA", [&](const vo_delta_t& v) {
    pending.utime = v.utime;
    pending.has_vo = true;
    pending.vo = OdometryFromMsg(v);
    StepRecord& rec = steps.OnVo(v);
    for (LocalizationFilter* f : filters) {
      Stopwatch sw;
      rec.out.push_back(f->Update(pending));
      rec.step_ms.push_back(sw.ElapsedMs());
    }
    pending = FilterInput();
  });
  FinishRead(log.Run(log_path), &res);  // throws maploc::Error naming the log when it cannot be read
  return res;
}

FilterOutput FromPoseMsg(const pose_mcl_t& m) {
  FilterOutput o;
  o.utime = m.utime;
  o.state = static_cast<FilterState>(m.state);
  o.x = m.x;
  o.y = m.y;
  o.heading_rad = m.heading_rad;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) o.cov(r, c) = m.cov[r * 3 + c];
  o.scale_mean = m.scale_mean;
  o.scale_std = m.scale_std;
  o.on_road = m.on_road;
  o.num_particles = m.num_particles;
  o.ess = m.ess;
  o.mode_weight = m.mode_weight;
  o.reinit_count = m.reinit_count;
  o.measurement_applied = m.measurement_applied;
  return o;
}

ReplayResult ReadRecording(const std::string& log_path, const std::vector<std::string>& pose_channels,
                           const std::vector<std::string>& names, double scale_window_m) {
  ReplayResult res;
  res.filter_names = names;
  StepBuilder steps(&res, scale_window_m);
  runtime::LogDispatch log;
  steps.Attach(&log);
  log.On<place_match_t>("PLACE_MATCH", [&](const place_match_t& p) { steps.OnPlace(p); });
  log.On<vo_delta_t>("VO_DELTA", [&](const vo_delta_t& v) { steps.OnVo(v); });
  std::vector<std::map<int64_t, pose_mcl_t>> poses(pose_channels.size());
  for (size_t i = 0; i < pose_channels.size(); ++i)
    log.On<pose_mcl_t>(pose_channels[i], [&poses, i](const pose_mcl_t& m) { poses[i][m.utime] = m; });
  log.On<pose_smoothed_t>("POSE_SMOOTHED", [&](const pose_smoothed_t& m) {
    res.smoothed.push_back({m.utime, SE2(m.x, m.y, m.heading_rad), m.solve_ms});
  });
  FinishRead(log.Run(log_path), &res);
  // Each frame's estimate is the POSE_MCL stamped with its utime; a frame without one (the
  // filter had not stepped yet) keeps the previous estimate, not initialised at the start.
  for (size_t i = 0; i < poses.size(); ++i) {
    FilterOutput last;
    double last_ms = 0;
    for (StepRecord& s : res.steps) {
      const auto it = poses[i].find(s.utime);
      if (it != poses[i].end()) {
        last = FromPoseMsg(it->second);
        last_ms = it->second.step_ms;
        ++res.poses_matched;
      } else {
        last.measurement_applied = false;
        last_ms = 0;
      }
      s.out.push_back(last);
      s.step_ms.push_back(last_ms);
    }
  }
  return res;
}

ErrorStats ComputeStats(const std::vector<double>& pos, const std::vector<double>& head) {
  const eval::ErrorStats p = eval::SummarizeErrors(pos);
  ErrorStats s;
  s.n = p.n;
  if (p.n == 0) return s;
  s.mean_m = p.mean;
  s.rmse_m = p.rmse;
  s.median_m = p.median;
  s.max_m = p.max;
  const eval::ErrorStats h = eval::SummarizeErrors(head);
  s.heading_mean_deg = h.mean;
  s.heading_median_deg = h.median;
  s.heading_max_deg = h.max;
  return s;
}

}  // namespace maploc::mcl
