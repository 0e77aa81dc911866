#include "replay.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <fstream>

#include <fmt/format.h>

#include "maploc/common/error.hpp"
#include "maploc/common/result.hpp"
#include "maploc/common/time.hpp"
#include "maploc/config_t.hpp"
#include "maploc/ground_truth_t.hpp"
#include "maploc/landmark_obs_t.hpp"
#include "maploc/place_match_t.hpp"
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

ReplayResult ReplayLog(const std::string& log_path, std::vector<LocalizationFilter*> filters,
                       const std::vector<std::string>& names, double scale_window_m) {
  ReplayResult res;
  res.filter_names = names;
  FilterInput pending;
  bool have_gt = false;
  ground_truth_t gt{};
  int64_t t0 = -1;
  SE2 vo_pose;
  bool vo_started = false;
  double distance = 0;
  SE2 last_gt;
  bool have_last_gt = false;
  double first_ground_scale = -1;
  // Mono true scale: GT distance / raw VO distance over the last ~20 m.
  // Mono true scale: GT distance / raw VO distance over the last 20 m and over the window.
  TrailingRatio local(20.0), window(scale_window_m);
  double true_scale = NAN, true_scale_window = NAN;  // NaN until 5 m of VO are in
  runtime::LogDispatch log;
  // Times are relative to the log's first event, whatever its channel.
  log.OnAny([&](const runtime::LogEvent& ev) {
    if (t0 < 0) t0 = ev.timestamp_us;
  });
  log.On<config_t>("CONFIG", [&](const config_t& c) { res.config_yaml = c.yaml; });
  log.On<ground_truth_t>("GROUND_TRUTH", [&](const ground_truth_t& m) {
    gt = m;
    const SE2 g(gt.x, gt.y, gt.heading_rad);
    if (have_last_gt) {
      const double step = (g.translation() - last_gt.translation()).norm();
      if (step < 20.0) distance += step;  // a kidnapping jump is not driven distance
    }
    last_gt = g;
    have_last_gt = have_gt = true;
    if (!vo_started) { vo_pose = g; vo_started = true; }
  });
  log.On<place_match_t>("PLACE_MATCH", [&](const place_match_t& p) {
    pending.has_place = true;
    pending.place = ToPlaceMatch(p);
    PlaceRecord pr;
    pr.t_s = (p.utime - t0) * 1e-6;
    pr.x = p.x;
    pr.y = p.y;
    pr.err_m = have_gt ? std::hypot(p.x - gt.x, p.y - gt.y) : NAN;
    res.places.push_back(pr);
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
    if (first_ground_scale < 0) first_ground_scale = v.kind == vo_delta_t::KIND_MONO && v.ground_scale > 0 ? v.ground_scale : 1.0;
    const double s0 = first_ground_scale;
    vo_pose = vo_pose * SE2(v.dx * s0, v.dy * s0, v.dheading);
    // True scale over the last 20 m (mono only meaningful).
    if (v.kind == vo_delta_t::KIND_MONO && !res.steps.empty() && have_gt) {
      const double g = std::hypot(gt.x - res.steps.back().gt.x, gt.y - res.steps.back().gt.y);
      const double r = std::hypot(v.dx, v.dy);
      if (g < 20.0) {  // a kidnapping jump is no VO step
        local.Add(g, r);
        window.Add(g, r);
        if (local.Ready(5.0)) true_scale = local.Ratio();
        if (window.Ready(5.0)) true_scale_window = window.Ratio();
      }
    }
    StepRecord rec;
    rec.utime = v.utime;
    rec.t_s = (v.utime - t0) * 1e-6;
    rec.distance_m = distance;
    rec.gt = SE2(gt.x, gt.y, gt.heading_rad);
    rec.vo = vo_pose;
    rec.true_scale = true_scale;
    rec.true_scale_window = true_scale_window;
    for (LocalizationFilter* f : filters) {
      Stopwatch sw;
      rec.out.push_back(f->Update(pending));
      rec.step_ms.push_back(sw.ElapsedMs());
    }
    res.steps.push_back(std::move(rec));
    pending = FilterInput();
  });
  res.log = log.Run(log_path);  // throws maploc::Error naming the log when it cannot be read
  res.decode_errors = res.log.total_decode_errors();
  // A damaged log still replays what it holds; say so before the numbers are read as a full run.
  if (!res.log.clean()) fmt::print(stderr, "warning: {}\n", res.log.Summary());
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
